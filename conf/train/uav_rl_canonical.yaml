# @package _global_
# uav_rl in the canonical frame of the UAV's group, O(2) about z (conf/groups/uav_o2.yaml: the
# group the random policy's sweep finds, rotate_z and reflect_x generating it). Every state is
# first turned and mirrored so that target 1 lies dead ahead (+x) and target 2 on the +y side;
# the policy acts in that frame and its velocity and yaw-rate commands are turned back
# (symsweep.canonical.wrappers.CanonicalVecEnv, inside VecNormalize). So the policy is exactly
# equivariant under every rotation about z and every mirror through the z axis, by
# construction. Same seed, budget and hyperparameters as uav_rl; docs/canonical.md.
#   python -m symsweep.train +train=uav_rl_canonical
defaults:
  - uav_rl
  - _self_

train:
  name: uav_rl_canonical    # -> data/policies/uav_rl_canonical.zip (+ .vecnormalize.pkl, .canonical.yaml, .json)
  canonical: uav_o2         # a conf/groups/ name, or a path to any group.yaml (symsweep.export writes them)
