# @package _global_
# Pusher policy #2: the same start (a clone of the scripted pusher, then PPO), another seed and
# other settings: more exploration noise to start from (std 0.3 N m), a larger step size, a
# wider clip range and shorter-sighted returns (gamma 0.98). The paper's two RL policies
# differed by training too, and so did what they kept of the symmetries.
#   python -m symsweep.train +train=pusher_rl2
defaults:
  - pusher_rl1
  - _self_

train:
  name: pusher_rl2
  seed: 1
  pretrain:
    exec_noise: 0.3
    log_std: -1.2
  hyperparams:
    learning_rate: 0.0002
    gamma: 0.98
    clip_range: 0.2
