# @package hydra.launcher
# Hydra's joblib launcher with two jobs at once (one per core on the 2-core machines this was
# sized on; each job trains with one torch thread). The experiments pick this launcher, so that
# `hydra/launcher=slurm` or `hydra/launcher=submitit_local` replaces it with all its settings.
#   python -m symsweep +experiment=quick hydra.launcher.n_jobs=8 -m
defaults:
  - joblib

n_jobs: 2
