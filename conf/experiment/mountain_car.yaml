# @package _global_
# Bring your own system: a gymnasium environment by ID, with a schema from config.
#   python -m symsweep +experiment=mountain_car -m
defaults:
  - override /env: mountain_car
  - override /hydra/launcher: local

experiment_name: mountain_car
data:
  n_traj: 4000

hydra:
  sweeper:
    params:
      env: mountain_car
      policy: random
      transform: identity,reflect_x,translate_x
