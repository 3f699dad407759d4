# @package _global_
# Pusher policy #2: PPO again, from another seed and with other settings: a wider network,
# shorter-sighted returns (gamma 0.97), an entropy bonus and a larger step size. The paper's
# two RL policies differed by training too, and so did what they kept of the symmetries.
#   python -m symsweep.train +train=pusher_rl2
defaults:
  - override /env: pusher

train:
  name: pusher_rl2
  algo: PPO
  seed: 1
  policy: MlpPolicy
  n_envs: 32
  total_timesteps: 4000000
  max_minutes: 20
  normalize: {obs: true, reward: true}
  hyperparams:
    n_steps: 128
    batch_size: 512
    n_epochs: 5
    learning_rate: 0.001
    gamma: 0.97
    gae_lambda: 0.9
    ent_coef: 0.005
    policy_kwargs: {net_arch: [128, 128]}
  num_threads: 1
  log_every: 250000
  force: false
