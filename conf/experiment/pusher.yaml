# @package _global_
# The paper's Table 1 rows on the PyBullet pusher, plus the identity control, for the random
# policy, two trained policies (conf/train/pusher_rl{1,2}.yaml: PPO fine-tuned from a clone of
# the scripted pusher; each is trained first if its file under data/policies/ is missing, for
# its 2M steps, the two side by side) and the scripted pusher itself, an exactly equivariant
# policy that controls for what the trained ones learnt.
#   python -m symsweep +experiment=pusher -m
defaults:
  - override /env: pusher
  - override /policy: random_pusher
  - override /hydra/launcher: local

experiment_name: pusher
data:
  # Per policy (the paper used 10k, 32k and 10k); 100 steps at 20 Hz. 10,000 gives each cell
  # 4,000 test trajectories, which "symmetric" needs in a sweep this size: Holm over its 44
  # cells and their matched re-runs asks the first symmetric cell's equivalence p for about
  # 0.025 / 50, which at 2,000 a cell at chance misses about one time in five (rl2's identity
  # read 51.2%, trees 51.9, inconclusive, at 5,000), and at 4,000 about one in 400. The
  # discriminators' budgets are in steps, so only the rollouts cost more.
  n_traj: 10000
  max_traj: auto          # an undecided cell is rolled out again at 2x and 4x (docs/verdicts.md#more-trajectories)

hydra:
  sweeper:
    params:
      env: pusher
      policy: random_pusher,expert_pusher,rl1_pusher,rl2_pusher
      transform: identity,c2,c3,c4,c6,c8,rotate,reflect_x,reflect_y,translate_x,translate_y
