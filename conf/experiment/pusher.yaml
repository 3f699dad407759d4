# @package _global_
# The paper's Table 1 rows on the PyBullet pusher, plus the identity control, for the random
# policy and two PPO policies (conf/train/pusher_rl{1,2}.yaml; each is trained first if its
# file under data/policies/ is missing, at most 20 minutes each).
#   python -m symsweep +experiment=pusher -m
defaults:
  - override /env: pusher
  - override /policy: random_pusher
  - override /hydra/launcher: local

experiment_name: pusher
data:
  n_traj: 5000            # per policy (the paper used 10k, 32k and 10k); 100 steps at 20 Hz

hydra:
  sweeper:
    params:
      env: pusher
      policy: random_pusher,rl1_pusher,rl2_pusher
      transform: identity,c2,c3,c4,c6,c8,rotate,reflect_x,reflect_y,translate_x,translate_y
