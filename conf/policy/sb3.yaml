# Any stable-baselines3 policy file: policy=sb3 policy.agent.path=data/policies/ppo.zip
name: sb3
agent:
  _target_: symsweep.policies.sb3.SB3Policy
  path: ???
  algo: auto            # or PPO, SAC, TD3, A2C, DDPG, DQN
  deterministic: false
