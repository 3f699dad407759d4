# Replay the transformed actions open loop from transformed starts ("is the environment
# equivariant?"): class 0 re-runs tau's own actions from its own start, then transformed;
# class 1 runs g a_t from g s0. The policy is out of the loop, so any policy's data tests the
# environment alone.
mode: replay
