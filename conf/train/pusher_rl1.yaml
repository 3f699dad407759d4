# @package _global_
# Pusher policy #1: PPO, 64x64 tanh MLP, long-horizon returns (gamma 0.99).
# Reward: 10 x the ball's progress toward the target + the fingertip's progress toward the
# ball - a small torque cost (src/symsweep/envs/pusher.py). 32 PyBullet copies per step.
#   python -m symsweep.train +train=pusher_rl1
defaults:
  - override /env: pusher

train:
  name: pusher_rl1
  algo: PPO
  seed: 0
  policy: MlpPolicy
  n_envs: 32
  total_timesteps: 4000000
  max_minutes: 20           # wall-time cap on one core; whichever limit comes first stops training
  normalize: {obs: true, reward: true}
  hyperparams:
    n_steps: 256
    batch_size: 1024
    n_epochs: 10
    learning_rate: 0.0003
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0
    policy_kwargs: {net_arch: [64, 64]}
  num_threads: 1
  log_every: 250000
  force: false
