# @package _global_
# The paper's Table 2 rows on the UAV in wind, plus the identity control, for the random policy
# and the PPO policy trained on the batched simulator (conf/train/uav_rl.yaml; trained first if
# data/policies/uav_rl.zip is missing).
#   python -m symsweep +experiment=uav_wind -m
defaults:
  - override /env: uav_wind
  - override /policy: random_uav
  - override /hydra/launcher: local

experiment_name: uav_wind
data:
  n_traj: 5000
  max_traj: auto          # an undecided cell is rolled out again at 2x and 4x (docs/verdicts.md#more-trajectories)
  stride: 10              # the vehicle is simulated at 10 Hz and recorded at 1 Hz

hydra:
  sweeper:
    params:
      env: uav_wind
      policy: random_uav,rl_uav
      transform: identity,rotate_x,rotate_y,rotate_z,reflect_x,reflect_y,reflect_z,translate_x,translate_y,translate_z
