# Gaussian velocity and yaw-rate commands for the UAV: isotropic in the horizontal plane, so
# they add no asymmetry of their own about z; smaller vertically, to keep the vehicle flying.
name: random
agent:
  _target_: symsweep.policies.random.GaussianPolicy
  std: [3.0, 3.0, 1.0, 0.5]
