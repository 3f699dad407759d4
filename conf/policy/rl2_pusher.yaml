# PPO policy #2 for the pusher (conf/train/pusher_rl2.yaml). Train it once with
#   python -m symsweep.train +train=pusher_rl2
# (a sweep that names this policy trains it first if the file is missing).
name: rl2
train: pusher_rl2
agent:
  _target_: symsweep.policies.sb3.SB3Policy
  path: ${paths.data}/policies/pusher_rl2.zip
  algo: PPO
  deterministic: false
