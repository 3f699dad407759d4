# Policy #1 for the pusher: PPO fine-tuned from a clone of the scripted pusher
# (conf/train/pusher_rl1.yaml). Train it once with
#   python -m symsweep.train +train=pusher_rl1
# (a sweep that names this policy trains it first if the file is missing).
name: rl1
train: pusher_rl1
agent:
  _target_: symsweep.policies.sb3.SB3Policy
  path: ${paths.data}/policies/pusher_rl1.zip
  algo: PPO
  deterministic: false
