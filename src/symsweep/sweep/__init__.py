"""The edge: the Hydra callback around a multirun, the sweep grid, resolving a cell's config
into the typed specs the stages take, and one cell end to end.
"""
