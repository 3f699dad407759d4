# Gaussian joint torques for the pusher: the same scale on both joints, so the policy is
# invariant under every element of D4 (a reflection flips both torques' signs). A std of half
# the torque limit keeps most draws below the +-1 N m clip.
name: random
agent:
  _target_: symsweep.policies.random.GaussianPolicy
  std: 0.5
