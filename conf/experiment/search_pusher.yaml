# @package _global_
# The PyBullet pusher's physics, random policy: its group is D4 of the pen (walls perpendicular
# to x and y about the arm's base). The search must find the mirror lines at 0, 45, 90 and 135
# degrees (within 1) and the quarter turn, and nothing else; SO(2) (rotate) reads asymmetric
# because the walls break it. The walls matter only to the episodes whose ball reaches one, a tail
# the kernel distance reads as the identity's noise (every mirror and turn "the whole circle":
# docs/search.md#the-pusher), so the objective is the trees' held-out AUC, trained per candidate.
#   python -m symsweep.search +experiment=search_pusher
defaults:
  - override /env: pusher
  - override /policy: random_pusher
  - override /hydra/launcher: local

experiment_name: search_pusher
data:
  n_traj: 10000           # the certificate's: the pusher sweep's size and growth, so the cells both run (identity, rotate) are one
  max_traj: auto          # an undecided cell is rolled out again at 2x and 4x, as the sweeps' (docs/verdicts.md#more-trajectories)
search:
  n_traj: 6000            # the search's own, from an independent stream
  objective: trees
