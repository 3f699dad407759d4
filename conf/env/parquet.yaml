# Trajectories recorded elsewhere, from Parquet: no simulator runs.
#   python -m symsweep env=parquet policy=recorded env.path='logs/*.parquet' env.schema=schema.yaml
# Needs one row per time step, a trajectory id column, and the schema's columns.
name: parquet
path: ???               # a file or a glob
traj_id_column: traj_id
t_column: t             # null if there is no time column: steps are then numbered 0, 1, ...
schema: ???             # inline mapping, or the path of a YAML file holding one
