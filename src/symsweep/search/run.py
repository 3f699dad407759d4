"""The search, end to end: its own rollout, the objective, every family, then the certificate.

:func:`search` is what ``python -m symsweep.search`` runs, on the config its edge composed;
tests call it directly. The search's trajectories are a rollout of their own: the experiment's
system at ``search.n_traj`` trajectories and a seed derived from ``seed`` under the name
"search", an independent random stream, so no trajectory the certificate tests was seen by
the search (docs/search.md). A recorded dataset (``env=parquet``, ``env=minari``) has one set of
trajectories, so it is split by trajectory instead, one part for each (:mod:`symsweep.search.split`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from symsweep.data.cache import cached_json
from symsweep.data.store import read_trajectories
from symsweep.groups.algebra import plane_axis
from symsweep.schema.fields import Frame
from symsweep.search.certify import certify
from symsweep.search.families import SPHERE, families, whole_spec
from symsweep.search.objective import Halves, SummaryMMD
from symsweep.search.optimise import FamilyResult, search_family
from symsweep.search.outputs import write_resolution, write_search
from symsweep.search.sphere import (
    SphereFamily,
    SphereResult,
    search_sphere,
    snap_direction,
    snap_named,
    sphere_families,
    tilt_direction,
    whole_sphere_spec,
)
from symsweep.search.split import is_recorded, split_recorded
from symsweep.search.trees_objective import TreesAUC
from symsweep.stages.rollout import ensure_trajectories
from symsweep.sweep.systems import make_schema, resolve_source
from symsweep.tracking.results import Row
from symsweep.tracking.runs import GROUP_AXIS
from symsweep.util.containers import plain
from symsweep.util.errors import ConfigError
from symsweep.util.progress import progress_bar
from symsweep.util.seeding import content_hash, derive_seed, rng_for

log = logging.getLogger(__name__)


@dataclass
class SearchOutcome:
    """The search's findings, the cells it certified, and the report's rows for them."""

    results: list[FamilyResult]
    identity_null: tuple[float, float]  # the identity's objective and the null quantile
    transforms: list[str]  # every cell certified, the identity control first
    files: list[Path]
    objective: str = "mmd"  # search.objective: what the profile's values are
    parent_id: str | None = None
    rows: list[Row] | None = None
    about: str | None = None  # the axis the circles turned about, where it is not the frame's (plane_axis)


def search_seed(seed: int) -> int:
    """The seed of the search's rollout: the stream "search" under ``seed`` (31 bits, for file names)."""
    return derive_seed(seed, "search") % (2**31)


def check_recorded(cfg: DictConfig) -> None:
    """A recorded dataset has one set of trajectories, which the search and the certificate
    cannot share: split it (search/split.py) before any work, so a dataset too small for two
    parts is refused first; a rerun finds the split made."""
    if is_recorded(cfg):
        split_recorded(cfg)


def search_data(cfg: DictConfig):
    """The search's own trajectories and the schema they are fed with: a rollout of its own
    (made if missing), or a recorded dataset's search part (search/split.py)."""
    s = cfg.search
    schema = make_schema(cfg.env, cfg.policy)
    if is_recorded(cfg):
        path = split_recorded(cfg).search
    else:
        sub = OmegaConf.merge(cfg, {"seed": search_seed(int(cfg.seed)), "data": {"n_traj": int(s.n_traj)}})
        path = ensure_trajectories(resolve_source(sub))
    return read_trajectories(path, columns=schema.columns), schema


#: Bump when what the search computes changes: cached searches of an older scheme are redone.
SEARCH_SCHEME = 3  # 3: a named element in place of a fitted one beside it (optimise.prefer_named)
#: ``search.objective``: the kernel distance (cheap; sees the bulk of the summaries' law) or the
#: trees' held-out AUC (a trained discriminator per candidate; sees tails such as a pen's walls).
OBJECTIVES = {"mmd": SummaryMMD, "trees": TreesAUC}


def check_objective(s: DictConfig) -> str:
    """``search.objective``'s name, checked before any work."""
    name = str(s.get("objective", "mmd"))
    if name not in OBJECTIVES:
        raise ConfigError(f"search.objective: unknown objective {name!r}; pick from {', '.join(OBJECTIVES)} "
                          "(docs/search.md#objective)")
    return name


def make_objective(s: DictConfig, trajs, schema, seed: int) -> Halves:
    """The objective ``search.objective`` names, on the search's trajectories."""
    name = check_objective(s)
    if name == "trees":
        t = s.trees
        return TreesAUC(trajs, schema, seed, int(t.max_iter), int(t.max_leaf_nodes), float(t.learning_rate),
                        int(t.num_threads))
    return SummaryMMD(trajs, schema, seed)


def refine_bound(s: DictConfig) -> float:
    """``search.refine_within``, checked before any work: a circle's grid minimum above this
    many acceptance lines is not refined (optimise.search_family)."""
    value = s.get("refine_within", 10.0)
    try:
        bound = float(value)
    except (TypeError, ValueError):
        bound = float("nan")
    if not bound > 0:
        raise ConfigError(f"search.refine_within: {value!r} is not a positive number of acceptance lines; give one "
                          "(default 10; search.refine_within=inf refines every minimum) (docs/search.md#refinement)")
    return bound


#: Settings that decide which cells run after the search, not what the search finds.
_AFTER = ("certify", "tilts")

Result = FamilyResult | SphereResult


def search_settings(s: DictConfig, recorded: bool) -> dict:
    """The ``search`` settings that decide what the search finds, for its cache key: not those
    that decide only which cells run after it (``_AFTER``), nor, on a recorded dataset, the
    rollout size ``n_traj``, which does not apply there (its search part is a fraction of what was
    recorded), so changing it does not redo a search that would come out the same."""
    return {k: v for k, v in plain(s).items() if k not in _AFTER and not (recorded and k == "n_traj")}


def run_search(cfg: DictConfig) -> SearchOutcome:
    """Search every family in ``search.families`` (or read the same search back from its cache
    under ``paths.data/search``: it is a deterministic function of its data and settings, so a
    rerun with another certificate size pays only for the cells) and list the cells to certify."""
    check_recorded(cfg)
    s = cfg.search
    schema = make_schema(cfg.env, cfg.policy)
    families(schema, list(s.families))  # every name checked against the frame before any work
    name = check_objective(s)
    refine_bound(s)
    source = resolve_source(OmegaConf.merge(cfg, {"seed": search_seed(int(cfg.seed)), "data": {"n_traj": int(s.n_traj)}}))
    key = content_hash({"source": source.key, "schema": schema.to_dict(), "seed": int(cfg.seed), "scheme": SEARCH_SCHEME,
                        "search": search_settings(s, is_recorded(cfg))})
    path = Path(cfg.paths.data) / "search" / str(cfg.env.name) / str(cfg.policy.name) / f"{key}.json"

    def make() -> dict:
        results, stat, threshold = find(cfg)
        return {"identity": [stat, threshold], "objective": name,
                "results": [{**r.to_dict(), "about": _about_of(r)} for r in results]}

    def read(saved: dict) -> tuple[list[Result], float, float]:
        results: list[Result] = []
        for d in saved["results"]:
            if d["family"] in SPHERE:
                results.append(SphereResult.from_dict(d, SphereFamily(d["family"], schema.frame)))
            else:
                results.append(FamilyResult.from_dict(d, families(schema, [d["family"]], d.get("about"))[0]))
        return results, float(saved["identity"][0]), float(saved["identity"][1])

    results, stat, threshold = cached_json(path, make, read, "search")
    transforms = ["identity"]
    for r in results:
        if r.whole:
            transforms.append(whole_spec(r.family) if isinstance(r, FamilyResult) else whole_sphere_spec(r.family))
        transforms += [t for t in r.proposals if t not in transforms]
    for r in results:  # each family is also tested whole: SO(2) against the C4 the search found
        if isinstance(r, FamilyResult) and r.family.name == "rot" and whole_spec(r.family) not in transforms:
            transforms.append(whole_spec(r.family))
    transforms = list(dict.fromkeys(transforms + tilted(results, [float(d) for d in s.tilts])))
    about = found_axis(results, schema.frame)
    files = write_search(results, (stat, threshold), transforms, Path(cfg.paths.outputs) / cfg.experiment_name,
                         unit=OBJECTIVES[name].unit, frame=schema.frame, about=about)
    return SearchOutcome(results, (stat, threshold), transforms, files, objective=name, about=about)


def found_axis(results: list[Result], frame: Frame) -> str | None:
    """The axis the circles turned about, where it is off the frame's rotation axis (the axis
    family found it there): the group the cells certify turns about it, and groups.md says so."""
    return plane_axis(frame, next((_about_of(r) for r in results if isinstance(r, FamilyResult)), None))


def _about_of(r: Result) -> str | None:
    """The axis a 3d circle turned about (a frame axis or a direction), for the cache."""
    if isinstance(r, FamilyResult):
        return r.family.suffix[1:] or None
    return None


def find(cfg: DictConfig) -> tuple[list[Result], float, float]:
    """The search itself: the objective on the search's trajectories, minimised over each family
    of ``search.families``. The sphere families run first; the circles then turn about the axis
    the ``axis`` family found (its best kept minimum), or about the frame's rotation axis.
    Returns each family's result, the identity's objective and the null quantile."""
    s = cfg.search
    trajs, schema = search_data(cfg)
    objective = make_objective(s, trajs, schema, derive_seed(int(cfg.seed), "search", "objective"))
    stat, threshold = objective.reference(float(s.alpha), int(s.n_perm))
    log.info("search: %d trajectories; identity %s %.3g, null %.0f%% quantile %.3g", objective.n_traj,
             objective.unit, stat, 100 * (1 - float(s.alpha)), threshold)
    grid = {k: float(v) for k, v in plain(s.grid_deg).items()}
    bound = refine_bound(s)
    names = list(s.families)
    results: list[Result] = []
    rng = rng_for(int(cfg.seed), "search", "starts")
    p_value = lambda spec: objective.p_value(spec, int(s.n_perm))  # noqa: E731
    axis = None
    with progress_bar() as bar:
        for fam in sphere_families(schema.frame, names):
            n = int(s.sphere_points)
            task = bar.add_task(f"search {fam.name}", total=n + 60 * (3 + int(s.sphere_starts)))
            result = search_sphere(objective, p_value, fam, n, int(s.sphere_starts), threshold, float(s.alpha),
                                   float(s.resolution), float(s.named_tolerance), float(s.whole_fraction),
                                   on_eval=lambda t=task: bar.advance(t))
            results.append(result)
            if fam.name == "axis" and not result.whole and result.best() is not None:
                best = snap_named(fam, result.best(), float(s.named_tolerance))
                axis = fam.direction_name(snap_direction(fam, best, float(s.resolution)))
            log.info("search %s: minima %s; %s", fam.name,
                     ", ".join(f"{fam.direction_name(np.asarray(m.u))} (p={m.p_value:.2g})" for m in result.minima)
                     or "none", "the whole sphere" if result.whole else (result.lattice or "nothing kept"))
        for fam in families(schema, names, axis):
            step = grid.get(fam.name, 2.0)
            task = bar.add_task(f"search {fam.name}{fam.suffix}", total=int(fam.period / step) + 40)
            result = search_family(objective, p_value, fam, step, int(s.random_starts), rng, threshold,
                                   float(s.alpha), float(s.resolution), float(s.whole_fraction),
                                   on_eval=lambda t=task: bar.advance(t), profile_starts=int(s.profile_starts),
                                   refine_within=bound)
            results.append(result)
            log.info("search %s: minima %s; %s%s", fam.name,
                     ", ".join(f"{m.deg:.2f} (p={m.p_value:.2g})" for m in result.minima) or "none",
                     "the whole circle" if result.whole else (result.lattice or "nothing kept"),
                     f"; {len(result.unrefined)} grid minima above {bound:g} acceptance lines "
                     "not refined" if result.unrefined else "")
    return results, stat, threshold


def tilted_pairs(results: list[Result], tilts: list[float]) -> list[tuple[str, float, str]]:
    """The resolution cells as (proposal, tilt, tilted spec): each proposed element turned by
    each ``tilt`` (degrees). A circle's point moves along its circle; a direction on the sphere
    is tilted by the angle away from where it points (towards azimuth 0 for a frame axis); a
    set (a composed family, or a family read whole) is not tilted: a tilted member is a member."""
    out = []
    for r in results:
        if r.whole:
            continue
        for spec in r.proposals:
            if "+" in spec:
                continue
            for t in tilts:
                if isinstance(r, FamilyResult):
                    out.append((spec, t, r.family.spec(float(spec[len(r.family.name):].split("_")[0]) + t)))
                else:
                    out.append((spec, t, r.family.spec(tilt_direction(r.family, spec, t))))
    return out


def tilted(results: list[Result], tilts: list[float]) -> list[str]:
    """The resolution cells' specs, each once."""
    return list(dict.fromkeys(spec for _, _, spec in tilted_pairs(results, tilts)))


def search(cfg: DictConfig) -> SearchOutcome:
    """The search, then (``search.certify``) its certificate on fresh trajectories."""
    outcome = run_search(cfg)
    if bool(cfg.search.certify):
        params = {f"search.{k}": v for k, v in plain(cfg.search).items()}
        if outcome.about is not None:  # groups.md names the group about the axis found (stages/group_summary)
            params[GROUP_AXIS] = outcome.about
        outcome.parent_id, outcome.rows = certify(cfg, outcome.transforms, params, outcome.files)
        pairs = tilted_pairs(outcome.results, [float(d) for d in cfg.search.tilts])
        if pairs:
            write_resolution(pairs, outcome.rows, Path(cfg.paths.outputs) / cfg.experiment_name)
        for line in blind_spots(outcome):
            log.warning(line)
    return outcome


def blind_spots(outcome: SearchOutcome) -> list[str]:
    """A family the search read whole, whose whole element the certificate reads asymmetric:
    the search's objective did not see an asymmetry the discriminators do, so the family's true
    elements (if any) were never proposed. Said, with what to do, rather than left as a trivial
    group (the pusher under the MMD: docs/search.md#the-pusher)."""
    verdict = {r.transform.partition("@")[0]: r.verdict for r in outcome.rows or [] if r.best_answer}
    out = []
    for r in outcome.results:
        if not r.whole:
            continue
        spec = whole_spec(r.family) if isinstance(r, FamilyResult) else whole_sphere_spec(r.family)
        if verdict.get(spec) == "asymmetric":
            hint = ("search again with search.objective=trees, which trains a discriminator per candidate"
                    if outcome.objective == "mmd" else "more search trajectories (search.n_traj) would sharpen it")
            out.append(f"search: the objective ({outcome.objective}) read the family {r.family.name!r} whole, "
                       f"but the certificate reads {spec} asymmetric: the search was blind to what breaks it; {hint}")
    return out
