# @package _global_
# The quick billiard sweep: the README's main command.
#   python -m symsweep +experiment=quick -m
defaults:
  - override /env: billiard
  - override /hydra/launcher: local

experiment_name: quick
data:
  n_traj: 5000

hydra:
  sweeper:
    params:
      env: billiard
      policy: random
      transform: identity,c2,c3,c4,c8,rotate,reflect_x,reflect_y,translate_x
