# A local Minari dataset, by ID (docs/bring-your-own.md#minari-datasets): no simulator runs,
# unless test=interventional|replay re-simulates from its starts in its recovered env.
#   python -m symsweep env=minari policy=recorded env.dataset_id=<namespace/name-vN> env.schema=schema.yaml
# Datasets are looked up under ~/.minari/datasets, or $MINARI_DATASETS_PATH.
# `python -m symsweep.schema --minari <id>` prints the spaces and a schema skeleton to fill in.
name: ${.dataset_id}
dataset_id: ???
schema: ???             # inline mapping, or the path of a YAML file holding one
# For test=interventional|replay (docs/interventions.md): the env comes from the dataset's
# recover_environment(); a built-in reset hook serves CartPole, Pendulum, Acrobot and
# MountainCar(Continuous), else name your own as module:function.
reset_to: null
max_steps: null         # horizon of a re-simulated episode; null: the recovered env's time limit
sim:
  _target_: symsweep.envs.minari_sim.MinariSim
  dataset_id: ${..dataset_id}
  horizon: ${..max_steps}
  reset_to: ${..reset_to}
