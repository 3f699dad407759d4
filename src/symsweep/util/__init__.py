"""Small helpers every layer uses: OmegaConf containers, named seeds and hashes, the typed
errors and their one exit policy, progress bars. Nothing here imports the rest of symsweep.
"""
