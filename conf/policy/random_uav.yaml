# Gaussian velocity and yaw-rate commands for the UAV: isotropic in the horizontal plane, so
# they add no asymmetry of their own about z; smaller vertically, to keep the vehicle flying.
name: random
# The random policy never looks at the targets, so they are no part of its behaviour: the
# discriminator is not fed them (the paper transforms the targets only for the trained policy).
unobserved: [target1, target2]
agent:
  _target_: symsweep.policies.random.GaussianPolicy
  std: [3.0, 3.0, 1.0, 0.5]
