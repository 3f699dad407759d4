# symsweep's primary config. Groups: env, policy, transform, discriminator, experiment.
#   python -m symsweep +experiment=quick -m
defaults:
  - env: billiard
  - policy: random
  - transform: identity
  - discriminator: gru
  - _self_

# MLflow experiment name, and outputs/<experiment>/ for the tables.
experiment_name: default
# One seed fixes every draw: rollout, split, labels, transform elements, init, batch order.
seed: 0

data:
  n_traj: 5000            # per (env, policy, seed); half transformed; 2,000 land in the test split
  splits: {train: 0.5, val: 0.1, test: 0.4}
  rollout_batch: 4096     # simulator batch size
  stride: 1               # record every k-th step (the simulator still runs every step)

verdict:
  margin: 0.05            # equivalence margin eps: symmetric if the CI lies in 0.5 +- eps
  alpha: 0.01             # asymmetric if the one-sided binomial p < alpha
  confidence: 0.95

control:
  initial_state: true     # run the two-sample test on initial states alone
  matching: auto          # off | auto (when confounded) | on: re-test on matched starts

paths:
  data: data
  outputs: outputs

mlflow:
  tracking_uri: ${oc.env:MLFLOW_TRACKING_URI,sqlite:///mlflow.db}
  artifact_root: mlartifacts

report:
  on_multirun_end: true

hydra:
  job:
    chdir: false
  run:
    dir: multirun/${experiment_name}/single/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${experiment_name}/${now:%Y-%m-%d_%H-%M-%S}
  callbacks:
    symsweep:
      _target_: symsweep.callbacks.SweepCallback
