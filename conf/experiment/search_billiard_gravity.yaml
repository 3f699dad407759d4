# @package _global_
# The billiard with gravity along -y: its group is the one mirror that keeps gravity, the line
# at 90 degrees (reflect_x). The search must find that line and no other, and no rotation.
#   python -m symsweep.search +experiment=search_billiard_gravity
defaults:
  - override /env: billiard_gravity
  - override /hydra/launcher: local

experiment_name: search_billiard_gravity
data:
  # The certificate's trajectories: 4,000 test per cell, the quick sweep's size. At 4,000 (1,600 test)
  # the exact symmetries mirror75 (turned) and mirror90 (gravity) were inconclusive after Holm
  # (docs/search.md).
  n_traj: 10000
  max_traj: auto          # an undecided cell is rolled out again at 2x and 4x, as the sweeps' (docs/verdicts.md#more-trajectories)
search:
  n_traj: 6000    # the search's own, from an independent stream
