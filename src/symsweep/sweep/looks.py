"""More trajectories for an undecided cell (``data.max_traj``), at planned sizes.

A cell that reads inconclusive or underpowered on a system symsweep simulates is not a final
answer: the simulator can give more. With ``data.max_traj`` set, a cell is planned at the
sizes n, 2n, 4n, ... up to ``max_traj`` (the last size is ``max_traj`` itself; ``auto`` is 4n),
each a fresh rollout of the cell's source with its own splits and labels. The cell is tested
at the first size; while it stays inconclusive or underpowered, at the next
(:mod:`symsweep.sweep.cell`).

Why the level holds: size l may spend the share w_l of it (half at the first size, half of
the rest at the next, and the last keeps what is left), so every p-value at that size, for
"asymmetric" and for "symmetric" alike, is divided by w_l. The cell reports the p-values of
the size it stopped at, and for any t the chance that they lie below t is at most the sum over
the sizes of the chance that size l's raw p lies below w_l t, which is t: a weighted Bonferroni
over the planned sizes, valid whatever rule chose where to stop. So the cell's p-values stay
valid, and Holm across the sweep applies to them as to any cell's. Half the level at the first
size keeps a cell that decides there nearly as strong as with no looks planned.

Datasets (Parquet, Minari) hold what they hold: ``auto`` leaves them as given, and a number
is refused for them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from omegaconf import DictConfig, open_dict

from symsweep.stages.spec import CellSpec, RolloutSpec
from symsweep.util.errors import ConfigError

#: ``data.max_traj: auto``: this many times ``data.n_traj`` (two doublings) on a simulated source.
AUTO_GROWTH = 4


def planned_sizes(n_traj: int, max_traj: object) -> list[int]:
    """The sizes a cell may be tested at: ``n_traj`` doubled while within ``max_traj``, and
    ``max_traj`` itself last. ``None`` (the default): ``n_traj`` alone."""
    if max_traj is None:
        return [n_traj]
    if max_traj == "auto":
        max_traj = AUTO_GROWTH * n_traj
    if isinstance(max_traj, bool) or not isinstance(max_traj, int) or max_traj < n_traj:
        raise ConfigError(f"data.max_traj must be null, auto or a whole number >= data.n_traj ({n_traj}), got "
                          f"{max_traj!r}: it is the most trajectories an undecided cell may be rolled out with")
    sizes = [n_traj]
    while 2 * sizes[-1] <= max_traj:
        sizes.append(2 * sizes[-1])
    if sizes[-1] < max_traj:
        sizes.append(max_traj)
    return sizes


def shares(looks: int) -> list[float]:
    """The level's share at each of ``looks`` sizes: 1/2, 1/4, ..., the last keeps the rest."""
    if looks == 1:
        return [1.0]
    return [0.5 ** (i + 1) for i in range(looks - 1)] + [0.5 ** (looks - 1)]


def with_looks(cfg: DictConfig, spec: CellSpec, resolve: Callable[[DictConfig], CellSpec]) -> CellSpec:
    """``spec`` with its planned looks: the same cell resolved (by ``resolve``, the edge's
    ``resolve_cell``) at each larger size, and every size's test told its share of the level."""
    max_traj = cfg.data.get("max_traj")
    if not isinstance(spec.source, RolloutSpec):
        if max_traj not in (None, "auto"):
            raise ConfigError("data.max_traj rolls out more trajectories, but this source is a dataset "
                              f"({type(spec.source).__name__}), which stays as given: drop data.max_traj")
        return spec
    sizes = planned_sizes(int(cfg.data.n_traj), max_traj)
    if len(sizes) == 1:
        return spec
    share = shares(len(sizes))
    looks = []
    for size, w in zip(sizes[1:], share[1:], strict=True):
        bigger = cfg.copy()
        with open_dict(bigger):
            bigger.data.n_traj = size
            bigger.data.max_traj = None
        look = resolve(bigger)
        looks.append(replace(look, test=replace(look.test, look_share=w)))
    return replace(spec, test=replace(spec.test, look_share=share[0]), looks=tuple(looks))
