"""More trajectories for an undecided cell (``data.max_traj``), at planned sizes.

A cell that reads inconclusive or underpowered on a system symsweep simulates is not a final
answer: the simulator can give more. With ``data.max_traj`` set, a cell is planned at the
sizes n, 2n, 4n, ... up to ``max_traj`` (the last size is ``max_traj`` itself), each a fresh
rollout of the cell's source with its own splits and labels. The cell is tested at the first
size; while it stays inconclusive or underpowered, at the next (:mod:`symsweep.sweep.cell`).

Why the level holds: every p-value of the cell, for "asymmetric" and for "symmetric" alike, is
multiplied by L, the number of planned sizes (``TestSpec.looks``). The cell reports the
p-values of the size it stopped at, and for any t the chance that L times those lies below t
is at most the sum over the L sizes of the chance that one size's lies below t / L, which is
t: Bonferroni over the planned looks, valid whatever rule chose where to stop. So the cell's
p-values stay valid, and Holm across the sweep applies to them as to any cell's.

Datasets (Parquet, Minari) hold what they hold: ``max_traj`` is refused for them.
"""

from __future__ import annotations

from dataclasses import replace

from omegaconf import DictConfig, open_dict

from symsweep.stages.spec import CellSpec, RolloutSpec
from symsweep.util.errors import ConfigError


def planned_sizes(n_traj: int, max_traj: object) -> list[int]:
    """The sizes a cell may be tested at: ``n_traj`` doubled while within ``max_traj``, and
    ``max_traj`` itself last. ``None`` (the default): ``n_traj`` alone."""
    if max_traj is None:
        return [n_traj]
    if isinstance(max_traj, bool) or not isinstance(max_traj, int) or max_traj < n_traj:
        raise ConfigError(f"data.max_traj must be null or a whole number >= data.n_traj ({n_traj}), got {max_traj!r}: "
                          "it is the most trajectories an undecided cell may be rolled out with")
    sizes = [n_traj]
    while 2 * sizes[-1] <= max_traj:
        sizes.append(2 * sizes[-1])
    if sizes[-1] < max_traj:
        sizes.append(max_traj)
    return sizes


def with_looks(cfg: DictConfig, spec: CellSpec, resolve) -> CellSpec:
    """``spec`` with its planned looks: the same cell resolved (by ``resolve``, the edge's
    ``resolve_cell``) at each larger size, and every look's test told how many there are."""
    sizes = planned_sizes(int(cfg.data.n_traj), cfg.data.get("max_traj"))
    if len(sizes) == 1:
        return spec
    if not isinstance(spec.source, RolloutSpec):
        raise ConfigError("data.max_traj rolls out more trajectories, but this source is a dataset "
                          f"({type(spec.source).__name__}), which stays as given: drop data.max_traj")
    looks = []
    for size in sizes[1:]:
        bigger = cfg.copy()
        with open_dict(bigger):
            bigger.data.n_traj = size
            bigger.data.max_traj = None
        look = resolve(bigger)
        looks.append(replace(look, test=replace(look.test, looks=len(sizes))))
    return replace(spec, test=replace(spec.test, looks=len(sizes)), looks=tuple(looks))
