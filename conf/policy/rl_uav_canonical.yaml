# The PPO policy trained on the UAV in the canonical frame of O(2) about z
# (conf/train/uav_rl_canonical.yaml). SB3Policy finds the group beside the policy
# (uav_rl_canonical.canonical.yaml) and acts through it. Train it once with
#   python -m symsweep.train +train=uav_rl_canonical
# (a sweep that names this policy trains it first if the file is missing).
name: rl_canonical
train: uav_rl_canonical
agent:
  _target_: symsweep.policies.sb3.SB3Policy
  path: ${paths.data}/policies/uav_rl_canonical.zip
  algo: PPO
  deterministic: false
