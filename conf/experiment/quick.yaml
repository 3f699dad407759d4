# @package _global_
# The quick billiard sweep: the README's main command.
#   python -m symsweep +experiment=quick -m
defaults:
  - override /env: billiard
  - override /hydra/launcher: local

experiment_name: quick
data:
  # 4,000 test trajectories. "Symmetric" needs every symmetric cell's interval inside the
  # margin after Holm: at 2,000, a cell's accuracy strays far enough by chance about once in
  # 17 symmetric cells (billiard reflect_y, interventional, read inconclusive at seed 0); at 4,000 the
  # worst adjusted equivalence p of the sweep went from 6e-3 to 8e-7. The training budget is
  # counted in steps, so the sweep took the same time (3 min 11 s against 3 min 13 s, side by side).
  n_traj: 10000
  max_traj: auto          # an undecided cell is rolled out again at 2x and 4x (docs/verdicts.md#more-trajectories)

hydra:
  sweeper:
    params:
      env: billiard
      policy: random
      transform: identity,c2,c3,c4,c8,rotate,reflect_x,reflect_y,translate_x
