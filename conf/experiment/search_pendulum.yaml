# @package _global_
# gymnasium's Pendulum-v1 by its ID (env pendulum, through env=gymnasium): gravity leaves it one
# mirror, the vertical line at 0 degrees (reflect_y). The search must find that line and no
# other, and no rotation; the certificate reads rotate asymmetric.
#   python -m symsweep.search +experiment=search_pendulum
defaults:
  - override /env: pendulum
  - override /hydra/launcher: local

experiment_name: search_pendulum
data:
  n_traj: 4000
  max_traj: auto          # an undecided cell is rolled out again at 2x and 4x, as the sweeps' (docs/verdicts.md#more-trajectories)
search:
  n_traj: 3000            # the search's own, from an independent stream
