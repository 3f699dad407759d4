# Gaussian joint torques for the pusher, std 2 N m clipped to the +-1 N m limit (mostly
# bang-bang), each held for 5 steps (0.25 s). Held torques swing the arm, which then knocks the
# ball into a wall in 46% of the episodes; redrawn every step they mostly cancel, the arm
# jitters in place and only 10% do. The walls are the physics' only asymmetry, so they must be
# hit often for it to show: at hold 2 (25% of episodes) the discriminator still read C8 as
# symmetric (50.0%), at hold 5 it reads 67%.
# Torques are invariant under rotations about z and both flip sign under a reflection; an
# equal scale on both joints and a clip to a symmetric box keep the policy invariant under all
# of D4 and every rotation.
name: random
agent:
  _target_: symsweep.policies.random.GaussianPolicy
  std: 2.0
  hold: 5
