# @package _global_
# The UAV in wind, random policy: its group is O(2) about gravity (z, NED). The search runs the
# circles about the frame's rotation axis (z): every rotation and every mirror plane through z
# should read as one set, the whole circle (docs/search.md). Axes off z are not searched yet.
#   python -m symsweep.search +experiment=search_uav
defaults:
  - override /env: uav_wind
  - override /policy: random_uav
  - override /hydra/launcher: local

experiment_name: search_uav
data:
  n_traj: 5000
  stride: 10              # simulated at 10 Hz, recorded at 1 Hz, as the sweep's
search:
  n_traj: 4000
  grid_deg: {mirror: 2.0, rot: 4.0}
