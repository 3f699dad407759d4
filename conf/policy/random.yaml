# Isotropic Gaussian actions: reveal the symmetries of the physics itself.
name: random
agent:
  _target_: symsweep.policies.random.GaussianPolicy
  std: 2.0
