# symsweep's primary config. Groups: env, policy, transform, test, discriminator, experiment.
#   python -m symsweep +experiment=quick -m
defaults:
  - env: billiard
  - policy: random
  - transform: identity
  - test: observational   # observational | interventional | replay (docs/interventions.md)
  - discriminator: gru
  - override hydra/sweeper: closure
  - _self_

# MLflow experiment name, and outputs/<experiment>/ for the tables.
experiment_name: default
# One seed fixes every draw: rollout, split, labels, transform elements, init, batch order.
seed: 0

data:
  n_traj: 5000            # per (env, policy, seed); half transformed; 2,000 land in the test split
  # More trajectories for a cell that reads inconclusive or underpowered, on a simulated source
  # (docs/verdicts.md#more-trajectories): it is tested again at 2n, 4n, ... up to max_traj, and
  # every p-value is multiplied by the number of planned sizes (Bonferroni over the looks).
  # null: n_traj only. Refused for datasets (Parquet, Minari), which stay as given.
  max_traj: null
  splits: {train: 0.5, val: 0.1, test: 0.4}
  rollout_batch: 4096     # at most this many copies per simulator batch (batches are equal; each has its own stream)
  rollout_workers: 2      # processes that share a rollout's batches (1: all in this one); same data for any number
  stride: 1               # record every k-th step (the simulator still runs every step)
  # Cross-fitting (docs/verdicts.md#cross-fitting): K > 1 deals the trajectories into K folds
  # (each label balanced per fold) and scores fold k = 1..K-1 by discriminators trained on folds
  # 0..k-1 alone (early stopping on val / (train + val) of them; the splits above then only set
  # that share), testing on (K - 1)/K of the trajectories with laws that stay exact. 1: the
  # single split (the paper's setting). auto: 3 below 5,000 trajectories, 1 from there on: at
  # 2,000 the single split left 4 of the quick sweep's 5 symmetric cells inconclusive, at
  # 10,000 it decides every cell, and 3 folds cost 2 trainings per cell where it costs one.
  folds: auto

# How held-out scores become a verdict (docs/verdicts.md). A cell is asymmetric if any of six
# statistics (accuracy, AUC, tail count; of the GRU and of the trees) beats chance at alpha,
# Bonferroni within the cell and Holm across the sweep; symmetric only if both discriminators'
# accuracies are shown inside 0.5 +- margin and the planted control below was detected.
verdict:
  margin: 0.05            # eps: "symmetric" rules out a separation of TV > 2 eps = 0.1 by either discriminator
  alpha: 0.01             # level of "asymmetric" (and of the planted control's detection)
  confidence: 0.95        # equivalence is tested at (1 - confidence) / 2: "the 95% CI's upper end lies below 0.5 + margin"
  tail_fraction: 0.01     # the tail statistic counts transformed trajectories among the top 1% of test scores (at least 10)

# The second discriminator: gradient-boosted trees (scikit-learn HistGradientBoosting) on each
# trajectory's min, max, mean, std and first value of every fed feature, and its length. They
# find an extremum or a start value in one split where the GRU can sit at chance.
trees:
  enabled: true
  max_iter: 300
  learning_rate: 0.1
  max_leaf_nodes: 15
  min_samples_leaf: 5     # a rare violation (2% of 1,250 transformed train trajectories) must fit in a leaf
  l2_regularization: 0.0
  n_iter_no_change: 20    # early stopping on the validation split
  num_threads: 1          # OpenMP threads per job; jobs x threads should not exceed the cores

# No "symmetric" without shown power: the same test on the source's identity labelling with a
# fraction rho of the transformed class made impossible (stages/sensitivity.py). Rarities are
# tried smallest first; a cell whose dataset detects none at or below `required` is `underpowered`.
sensitivity:
  enabled: true           # false: no planted control, so no cell can be called symmetric
  rarities: [0.02, 0.05, 0.1, 0.2]
  required: 0.05

control:
  initial_state: true     # run the two-sample test on initial states alone
  # auto: a confounded cell is re-run interventionally (<transform>@intervened) where the env
  # can start from given states; off: never. Matching is then the fallback (recorded data).
  intervene: auto         # off | auto
  matching: auto          # off | auto (when confounded and not intervened) | on: re-test on matched starts

# Policies a sweep names by recipe (policy.train) and that are missing are trained before any
# cell runs, side by side; `overrides` go to every such recipe, e.g. a smoke test's tiny budget:
#   'policy_training.overrides=["train.total_timesteps=2048"]'
policy_training:
  workers: 2
  overrides: []

# python -m symsweep.evaluate +experiment=<name>: each policy's task measures
evaluate:
  n_episodes: 1000
  mirror: null        # e.g. reflect_x: also draw each policy's paths from mirrored starts
  n_paths: 5

paths:
  data: data
  outputs: outputs

mlflow:
  tracking_uri: ${oc.env:MLFLOW_TRACKING_URI,sqlite:///mlflow.db}
  artifact_root: mlartifacts

report:
  on_multirun_end: true
  # After the sweep, run the elements its groups predict but no cell tested, as more cells of
  # the same sweep (groups.md then checks them: a predicted element that reads asymmetric is a
  # contradiction). See docs/groups.md.
  closure: false

hydra:
  job:
    chdir: false
  run:
    dir: multirun/${experiment_name}/single/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${experiment_name}/${now:%Y-%m-%d_%H-%M-%S}
  callbacks:
    symsweep:
      _target_: symsweep.sweep.callbacks.SweepCallback
