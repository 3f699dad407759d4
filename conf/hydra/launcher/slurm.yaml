# @package hydra.launcher
# Hydra's submitit launcher for SLURM, with sizes that fit one sweep cell: one job per cell,
# one torch thread and two cores each (the rollout workers). Pick the partition and account:
#   python -m symsweep +experiment=uav_wind hydra/launcher=slurm \
#       hydra.launcher.partition=cpu hydra.launcher.account=myproj -m
# Point mlflow.tracking_uri at a shared `mlflow server` (sqlite on a network disk locks badly),
# and paths.data at a shared disk, so every node sees the same rollouts and runs.
defaults:
  - submitit_slurm

timeout_min: 120
cpus_per_task: 2
tasks_per_node: 1
mem_gb: 8
nodes: 1
array_parallelism: 64      # at most this many cells at once
partition: null
account: null
qos: null
setup: []                  # e.g. ["source /path/to/.venv/bin/activate"]
