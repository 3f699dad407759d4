# The scripted pusher (symsweep.policies.push_expert.PushExpert) that rl1 and rl2 are cloned
# from before PPO fine-tunes them. Its every decision is built from distances and angles
# between vectors, so it is exactly equivariant under every rotation and reflection: in a sweep
# it is the control that says which asymmetries the trained policies learnt for themselves.
name: expert
agent:
  _target_: symsweep.policies.push_expert.PushExpert
