"""Trajectories in memory and on disk: the trajectory set, labelled datasets and their splits,
validated Parquet reads and atomic writes, and the one cache helper every stage writes through.
"""
