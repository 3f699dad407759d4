# Gaussian joint torques for the pusher, std 2 N m clipped to the +-1 N m limit (mostly
# bang-bang), each held for 2 steps (0.1 s): held torques swing the arm, which then knocks the
# ball into the walls in about a quarter of the episodes, often enough for the walls'
# asymmetry to show (redrawn every step they mostly cancel and the arm jitters in place: 10%).
# Torques are invariant under rotations about z and both flip sign under a reflection; an
# equal scale on both joints and a clip to a symmetric box keep the policy invariant under all
# of D4 and every rotation.
name: random
agent:
  _target_: symsweep.policies.random.GaussianPolicy
  std: 2.0
  hold: 2
