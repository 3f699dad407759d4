# The search's primary config: the sweep's (conf/config.yaml) plus the search's own settings.
#   python -m symsweep.search +experiment=search_billiard_turned
# docs/search.md: the method, its claim and the measured tables.
defaults:
  - config
  - _self_

experiment_name: search

search:
  # The search's own rollout: this many trajectories, at a seed derived from `seed` (an
  # independent stream), so that the certificate (data.n_traj at `seed`) tests trajectories the
  # search never saw.
  n_traj: 4000
  # A recorded dataset (env=parquet, env=minari) has no second stream: it is split by trajectory,
  # by a draw seeded by `seed`, into the search's part (this fraction of its trajectories;
  # search.n_traj does not apply) and the certificate's part (the rest), on which the cells run
  # (src/symsweep/search/split.py).
  parquet_fraction: 0.4
  # mirror lines (planes through the rotation axis in 3d) and rotations about it; in 3d also
  # axis (rotation axes on the sphere), normal (mirror normals) and line (translation directions),
  # searched first, so that the circles then turn about the axis found (docs/search.md)
  families: [mirror, rot]
  # What is minimised: mmd (a kernel distance between the summaries of tau and g.tau; cheap, and
  # sees the bulk of their law) or trees (a fixed-budget discriminator's held-out AUC less 1/2,
  # two fits per candidate; it sees tails, such as the pusher's walls, that the MMD does not).
  # docs/search.md#objective
  objective: mmd
  trees: {max_iter: 100, max_leaf_nodes: 15, learning_rate: 0.1, num_threads: 1}   # objective=trees: its fixed budget
  grid_deg: {mirror: 1.0, rot: 2.0}   # the profile's step on each circle (degrees)
  random_starts: 4            # starts drawn uniformly on each circle, beside the named transforms'
  profile_starts: 12          # and the circle profile's lowest local minima, at most this many
  refine_within: 10           # a circle's grid minimum above this many acceptance lines is not refined (inf: all are)
  alpha: 0.01                 # a minimum is proposed unless the objective's permutation test rejects it at this level
  n_perm: 200                 # permutations of that test (and of the identity's null)
  resolution: 0.5             # proposals are rounded to this (degrees): the group algebra's grid (1/720 turn)
  whole_fraction: 0.9         # a family whose profile lies below the null quantile on this much of its circle is one set
  sphere_points: 150          # directions of the hemisphere lattice each sphere family is profiled on (~8 degrees apart)
  sphere_starts: 6            # the profile's lowest local minima refined, beside the frame's three axes
  named_tolerance: 2.0        # degrees: a frame axis this close to a found direction is proposed in its place (unless the objective rejects it)
  tilts: []                   # degrees: also certify each proposal turned by these (the certificate's resolution)
  certify: true               # false: the search alone (its tables and plot), no cells
