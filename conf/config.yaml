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
  rollout_batch: 4096     # at most this many copies per simulator batch (batches are equal; each has its own stream)
  rollout_workers: 2      # processes that share a rollout's batches (1: all in this one); same data for any number
  stride: 1               # record every k-th step (the simulator still runs every step)

verdict:
  margin: 0.05            # equivalence margin eps: symmetric if the CI lies in 0.5 +- eps
  alpha: 0.01             # asymmetric if the one-sided binomial p < alpha
  confidence: 0.95

control:
  initial_state: true     # run the two-sample test on initial states alone
  matching: auto          # off | auto (when confounded) | on: re-test on matched starts

# Policies a sweep names by recipe (policy.train) and that are missing are trained before any
# cell runs, side by side; `overrides` go to every such recipe, e.g. a smoke test's tiny budget:
#   'policy_training.overrides=["train.total_timesteps=2048"]'
policy_training:
  workers: 2
  overrides: []

# python -m symsweep.evaluate +experiment=<name>: each policy's task measures
evaluate:
  n_episodes: 1000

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
