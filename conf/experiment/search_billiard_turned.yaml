# @package _global_
# The billiard recorded in a camera frame turned by 30 degrees (env billiard_turned): none of the
# named mirrors is a symmetry, and the search must find the four at 30 + k*45 and the quarter turn.
#   python -m symsweep.search +experiment=search_billiard_turned
defaults:
  - override /env: billiard_turned
  - override /hydra/launcher: local

experiment_name: search_billiard_turned
data:
  # The certificate's trajectories: 4,000 test per cell, the quick sweep's size. At 4,000 (1,600 test)
  # the exact symmetries mirror75 (turned) and mirror90 (gravity) were inconclusive after Holm
  # (docs/search.md).
  n_traj: 10000
  max_traj: auto          # an undecided cell is rolled out again at 2x and 4x, as the sweeps' (docs/verdicts.md#more-trajectories)
search:
  n_traj: 6000    # the search's own, from an independent stream
