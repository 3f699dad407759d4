# The paper's discriminator: Linear(n->8) -> GRU(8->32, 1 layer) -> max-pool -> Linear(32->1).
embed_dim: 8
hidden_dim: 32
num_layers: 1
lr: 0.003
batch_size: 128
# The schedule is counted in gradient steps (mini-batches), so a small dataset gets as many
# updates as a large one: the old budget (60 epochs, patience 12 epochs) gave the billiard
# matched translation's 1,052 training trajectories ~120 steps, and it stopped at chance
# (49.9%); with these it reads 76.2% (benchmarks/discriminator_schedule.py, docs/benchmarks.md).
min_steps: 600            # floor: no early stop before it (capped by max_steps). That matched
                          # cell kept improving to step 1000; floors of 600, 1000 and 1500 all
                          # found that model, and 600 stops a symmetric cell soonest
max_steps: 2000           # ceiling: ~40 s for a billiard cell (64 steps) on one busy core
eval_every: 50            # steps between validation evaluations (points of the learning curve)
patience: 300             # steps after the floor without a new best validation loss, then stop
weight_decay: 0.0         # 1e-2 froze the pusher GRU at chance (loss 0.693 throughout)
num_threads: 1            # torch threads per job; jobs x threads should not exceed the cores
learned_tol: 0.001        # nats below chance some train loss must reach, or the cell never reads
                          # symmetric (History.learned: ten times the noise of a recorded loss)
# Options, off by default (the paper's discriminator). On the pusher's random policy the GRU
# misses the walls that the trees find; per-step differences (diffs) let it see the bounces:
# C3 51.9 -> 77.5, C8 68.9 -> 79.7, the general rotation 50.2 -> 52.5 (56.4 with crop: 0.5),
# identity and C4 unchanged (benchmarks/discriminator_schedule.py; docs/benchmarks.md).
crop: 0.0                 # > 0: each training batch sees a random window of ceil(crop x length) steps
diffs: false              # append x[t] - x[t-1] of the fed features
drop_static: false        # drop features constant within every trajectory
# Decisive stopping: the floor above protects a cell that looks symmetric; a cell already
# decided does not pay it. After each evaluation, training stops once the validation
# accuracy's exact (Clopper-Pearson) lower bound lies above 0.5 + decisive_margin, at level
# decisive_alpha / (max_steps / eval_every): Bonferroni over every look the budget allows, so
# the chance that any look stops on a model no better than 0.5 + margin is at most
# decisive_alpha. The test split is never looked at, so its p-values stay exact. The quick
# sweep's verdicts are unchanged with it, its symmetric cells identical; its decided cells stop
# at step 50-450 instead of 900-2,000 (docs/benchmarks.md#decisive-stopping). The GRU accuracy
# of a decided cell is then the one at which it was decided (c3: 66.3%), not its plateau
# (94.0%); decisive: false trains to the plateau.
decisive: true
decisive_margin: ${verdict.margin}
decisive_alpha: 0.01
# Where it trains: auto (a GPU when torch sees one, else the CPU) | cpu | cuda | cuda:N.
# cuda without a GPU stops the sweep before any work. The features go to the device once
# per cell; several jobs (hydra.launcher.n_jobs) can share one GPU (docs/benchmarks.md#gpu).
device: auto
