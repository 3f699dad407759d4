# Trajectories recorded elsewhere (env=parquet): no policy is run.
name: recorded
agent: null
