# @package _global_
# PPO on the UAV in wind: fly through target 1, then target 2 (reward: progress toward the
# next target, +10 per target, -10 for hitting the ground). Trained on the batched simulator
# itself, 128 vehicles per step.
#   python -m symsweep.train +train=uav_rl
defaults:
  - override /env: uav_wind

train:
  name: uav_rl              # -> data/policies/uav_rl.zip (+ .vecnormalize.pkl, .json)
  algo: PPO
  seed: 0                   # the policy's own seed: a sweep's seed does not retrain it
  policy: MlpPolicy
  n_envs: 128
  total_timesteps: 12000000
  max_minutes: 60           # a safety cap only: total_timesteps decides the policy, so it is the same on a
                            # busy machine; a cap that fires warns and is recorded (stopped_by in the .json)
  normalize: {obs: true, reward: true}
  hyperparams:
    n_steps: 128
    batch_size: 2048
    n_epochs: 5
    learning_rate: 0.0003
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0
    policy_kwargs: {net_arch: [64, 64]}
  num_threads: 1
  log_every: 500000
  force: false              # retrain even when the policy file matches this recipe
