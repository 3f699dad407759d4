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
    # Added with the two-discriminator rule (docs/verdicts.md); ``p_value`` above is the raw
    # p-value for asymmetry over all six statistics, ``p_adjusted`` its Holm correction across
    # the sweep's ``holm_family`` cells; likewise for the equivalence p-value.
    p_adjusted: float = float("nan")
    p_equivalence: float = float("nan")
    p_equivalence_adjusted: float = float("nan")
    holm_family: int = 0
    trees_accuracy: float = float("nan")
    gru_auc: float = float("nan")
    trees_auc: float = float("nan")
    learned: bool = True
    planted_rarity: float = float("nan")  # the smallest planted violation detected (NaN: none)
    planted_required: float = float("nan")  # what "symmetric" needed (NaN: no planted control)
    test: str = "observational"  # the test mode (config group ``test``): a row per mode
    refuted_by: str = ""  # why a cell that read symmetric is underpowered: another cell refutes it
    n_traj: int = 0  # trajectories that decided the row (summed over its seeds; 0: recorded before it was)
    #: the row that answers its transform (symsweep.tracking.answers): the cell as run, or the
    #: re-run its confound called for (``@intervened``, else ``@matched``)
    best_answer: bool = False

    @property
    def policy_label(self) -> str:
        """The policy, with the test mode unless it is the observational one: what tells two
        rows of one cell apart in a comparison or a scan (``rl (replay)``)."""
        return self.policy if self.test == "observational" else f"{self.policy} ({self.test})"
