# Re-simulate from transformed starts with the policy in the loop ("is the closed loop
# equivariant?"): class 0 is g tau, class 1 a new episode from g s0. Both start from the same
# distribution, so nothing is confounded. Needs a simulator that can start from given states
# (built in: billiard, the UAV, the pusher, classic control; env.reset_to for others).
mode: interventional
