"""Datasets recorded elsewhere, in the formats RL researchers keep them (Minari)."""
