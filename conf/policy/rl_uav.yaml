# The PPO policy trained on the UAV (conf/train/uav_rl.yaml). Train it once with
#   python -m symsweep.train +train=uav_rl
# (a sweep that names this policy trains it first if the file is missing).
name: rl
train: uav_rl
agent:
  _target_: symsweep.policies.sb3.SB3Policy
  path: ${paths.data}/policies/uav_rl.zip
  algo: PPO
  deterministic: false
