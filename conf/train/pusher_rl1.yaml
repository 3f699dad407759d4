# @package _global_
# Pusher policy #1: PPO fine-tuning of a policy cloned from the scripted pusher
# (symsweep.policies.push_expert.PushExpert). From scratch, neither PPO nor SAC learnt to push
# the ball anywhere (they learnt to reach it: 20-minute runs on the earlier, livelier ball, and
# 5-minute probes on this one); from the cloned start PPO has only to refine a behaviour that
# already works. Reward: 10 x the ball's progress toward the target
# + the fingertip's progress toward the ball - a small torque cost (src/symsweep/envs/pusher.py).
# The policy reads the raw state through PusherFeatures (cos/sin of the angles, the ball
# relative to the tip, the target relative to the ball, all in the frame of q1's quarter of the
# pen), so observations are not normalised.
#   python -m symsweep.train +train=pusher_rl1
defaults:
  - override /env: pusher

train:
  name: pusher_rl1
  algo: PPO
  seed: 0
  policy: MlpPolicy
  n_envs: 32
  total_timesteps: 2000000
  max_minutes: 60           # a safety cap only (pretraining included): total_timesteps decides the policy,
                            # so it is the same on a busy machine; a cap that fires warns and is recorded
  normalize: {obs: false, reward: true}
  pretrain:
    expert: {_target_: symsweep.policies.push_expert.PushExpert}
    episodes: 2000          # 200k demonstration steps
    exec_noise: 0.2         # N m of Gaussian noise on the executed (not the recorded) torques
    epochs: 20
    batch_size: 1024
    lr: 0.001
    value_weight: 0.5
    log_std: -1.6           # exploration noise PPO starts from (std 0.2 N m)
  hyperparams:
    n_steps: 128
    batch_size: 1024
    n_epochs: 5
    learning_rate: 0.0001
    gamma: 0.99
    gae_lambda: 0.95
    clip_range: 0.1
    ent_coef: 0.0
    policy_kwargs:
      net_arch: [256, 256]
      features_extractor_class: symsweep.policies.extractors.PusherFeatures
      # Build in the quarter-turn symmetry the random-policy sweep finds in the physics: the
      # general canonical rule (symsweep.canonical, docs/canonical.md) turns the state into
      # q1's canonical sector first, so the policy is exactly C4-invariant. `canonical` names
      # the group's generators (comma-separated) on the pusher's schema; c4 keeps this recipe,
      # and the policies trained from it, as they were. Reflections are left to training, so
      # whether they survive stays a finding.
      features_extractor_kwargs: {canonical: c4}
  num_threads: 1
  log_every: 100000
  force: false
