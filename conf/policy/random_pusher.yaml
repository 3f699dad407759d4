# Gaussian joint torques for the pusher, std 2 N m clipped to the +-1 N m limit: mostly
# bang-bang, so the arm swings hard and hits the ball into the walls often enough (about a
# quarter of the episodes) for the walls' asymmetry to show. Torques are invariant under
# rotations about z and both flip sign under a reflection; an equal scale on both joints and
# a clip to a symmetric box keep the policy invariant under all of D4 and every rotation.
name: random
agent:
  _target_: symsweep.policies.random.GaussianPolicy
  std: 2.0
