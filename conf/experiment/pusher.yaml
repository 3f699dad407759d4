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
  n_traj: 5000            # per policy (the paper used 10k, 32k and 10k); 100 steps at 20 Hz

hydra:
  sweeper:
    params:
      env: pusher
      policy: random_pusher,expert_pusher,rl1_pusher,rl2_pusher
      transform: identity,c2,c3,c4,c6,c8,rotate,reflect_x,reflect_y,translate_x,translate_y
