# Any registered gymnasium environment, by ID, with the field schema given in config:
#   python -m symsweep env=gymnasium env.id=Pendulum-v1 env.schema=path/to/schema.yaml
# `python -m symsweep.schema <env-id>` prints the spaces and a schema skeleton to fill in.
id: ???
name: ${.id}
kwargs: {}              # passed to gymnasium.make
imports: []             # packages that register the env (e.g. [ale_py])
max_steps: 200          # horizon of each rollout (the env may end an episode sooner)
# test=interventional|replay start episodes from given observations: built in for CartPole,
# Pendulum, Acrobot, MountainCar(Continuous); name your own as module:function
# (symsweep.envs.reset_hooks; docs/interventions.md)
reset_to: null
sim:
  _target_: symsweep.envs.gymnasium_sim.GymnasiumSim
  id: ${..id}
  kwargs: ${..kwargs}
  imports: ${..imports}
  horizon: ${..max_steps}
  reset_to: ${..reset_to}
schema: ???             # inline mapping, or the path of a YAML file holding one
