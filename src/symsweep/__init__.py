"""symsweep: find the symmetries of RL systems from trajectory data.

The data flows one way: env + policy --rollout--> trajectories.parquet
--transform--> labelled.parquet --discriminate--> MLflow run --report--> tables.
"""

__version__ = "0.1.0"
