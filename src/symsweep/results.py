"""A sweep's collated result for one cell: what every table, scan and comparison is made of.

It sits apart from the report stage that builds it so that the readers (``compare``, the scan
reports) depend on the row, not on the stage: the report imports them, never the reverse.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Row:
    """One (env, policy, transform) of a sweep, repeats over seeds pooled."""

    env: str
    policy: str
    transform: str
    accuracy: float
    ci_low: float
    ci_high: float
    p_value: float
    verdict: str
    n_test: int
    accuracy_std: float
    n_seeds: int
    init_accuracy: float
    error: str
