# @package _global_
# The UAV in wind, random policy: its group is O(2) about gravity (z, NED), with translations
# in x and y. The search is not told so: it looks for the rotation axis, the mirror normals and
# the translation lines on the sphere, then turns the circles about the axis it found
# (docs/search.md). Each proposal is also certified tilted by 10 degrees.
#   python -m symsweep.search +experiment=search_uav
defaults:
  - override /env: uav_wind
  - override /policy: random_uav
  - override /hydra/launcher: local

experiment_name: search_uav
data:
  n_traj: 5000
  max_traj: auto          # an undecided cell is rolled out again at 2x and 4x, as the sweeps' (docs/verdicts.md#more-trajectories)
  stride: 10              # simulated at 10 Hz, recorded at 1 Hz, as the sweep's
search:
  n_traj: 4000
  families: [axis, normal, line, mirror, rot]
  grid_deg: {mirror: 2.0, rot: 4.0}
  tilts: [10]
