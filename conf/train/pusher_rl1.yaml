# @package _global_
# Pusher policy #1: SAC, which learns far more from each PyBullet step than PPO does (the
# pusher simulates at ~5k steps/s, so samples, not updates, are what 20 minutes buys).
# Reward: 10 x the ball's progress toward the target + the fingertip's progress toward the
# ball - a small torque cost (src/symsweep/envs/pusher.py). 4 PyBullet copies per step.
#   python -m symsweep.train +train=pusher_rl1
defaults:
  - override /env: pusher

train:
  name: pusher_rl1
  algo: SAC
  seed: 0
  policy: MlpPolicy
  n_envs: 4
  total_timesteps: 1000000
  max_minutes: 20           # wall-time cap on one core; whichever limit comes first stops training
  normalize: {obs: true, reward: false}   # SAC wants the raw reward scale
  hyperparams:
    learning_starts: 5000
    buffer_size: 300000
    batch_size: 256
    learning_rate: 0.0003
    gamma: 0.98
    tau: 0.005
    train_freq: 1
    gradient_steps: 1
    policy_kwargs: {net_arch: [128, 128]}
  num_threads: 1
  log_every: 50000
  force: false
