"""One cell of a sweep, end to end: roll out, transform, discriminate, record.

This is what a Hydra job runs, on a :class:`~symsweep.stages.spec.CellSpec` its edge resolved. It
skips a cell that already finished under this sweep, reuses (without retraining) a cell that
finished identically in an earlier sweep, and otherwise runs and records it.

A confounded cell (its starts alone tell the classes apart) says nothing about the dynamics,
so it is re-run (:func:`reruns` decides which): interventionally, the same cell with class 1
simulated anew from the transformed starts (``<transform>@intervened``), wherever the env can
start from given states; else on matched starts (``<transform>@matched``), where the env
declares where its starts lie. Matching is skipped where the interventional re-run can run:
it keeps only the starts the classes share, and would spend a share of Holm's level on the
weaker answer. Each re-run is a child run of the sweep beside the raw cell, with a key of its
own, so a rerun of the sweep reuses it.

A re-run grows as the raw cell does (``data.max_traj``, :mod:`symsweep.sweep.looks`): it starts
at the size the raw cell was decided at and, while it stays inconclusive or underpowered, is
tested again at each larger planned size. At each size it spends the share of the level the
raw cell's plan gave that size, whatever size it starts at: where it starts depends on the
raw cell's data, and fixed shares keep its p-values valid whatever chose the start and the stop
(their sum over the sizes it may use is at most 1).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

from symsweep.data.labelled import Labelled
from symsweep.data.minari_store import dataset_dir
from symsweep.groups.algebra import frame_tag
from symsweep.stages.discriminate import CellResult, run_tests
from symsweep.stages.matching import matched_subset
from symsweep.stages.rollout import ensure_trajectories
from symsweep.stages.sensitivity import ensure_sensitivity
from symsweep.stages.spec import INTERVENTIONAL, CellSpec, MinariSpec, TestSpec
from symsweep.stages.transform import ensure_labelled, read_labelled
from symsweep.tracking.answers import INTERVENED, MATCHED
from symsweep.tracking.runs import (
    DATA_HASH,
    FRAME,
    LABELLED_HASH,
    PARENT_TAG,
    VERDICT,
    Tracker,
    cell_tags,
    display_name,
    run_name,
)
from symsweep.util.errors import DataError
from symsweep.util.progress import progress_bar
from symsweep.util.seeding import content_hash
from symsweep.verdicts.rule import CONFOUNDED

log = logging.getLogger(__name__)

#: Bump when what a cell or its re-runs decide from the same config changes. Cell keys carry
#: content, not this (each change that needs it gives a key of its own, as :func:`rerun_key`
#: does); a calibration does (benchmarks/search_calibration.py), so that seeds run under an
#: older scheme are not counted with newer ones. 2: re-runs grow (data.max_traj). 3: a start
#: difference confounds a cell on its p-value alone (stages/discriminate.CONFOUND_RULE 2).
#: 4: the start control runs both discriminators and every statistic (CONFOUND_RULE 3).
CELL_SCHEME = 4


#: A run's dataset inputs: context -> (file, content hash, profile).
Inputs = dict[str, tuple[Path, str, dict]]


@dataclass
class CellSummary:
    name: str
    verdict: str
    accuracy: float | None
    status: str  # ran, skipped, reused
    n_traj: int = 0  # trajectories the cell was decided on (a larger planned size: data.max_traj)


@dataclass(frozen=True)
class Where:
    """Where a cell's runs are recorded: the tracker, the experiment and the sweep's parent run."""

    tracker: Tracker
    experiment_id: str
    parent_id: str | None
    cells: int = 1  # the sweep's cell count: the family an undecided cell must decide in (data.max_traj)


def variant_name(spec: CellSpec, variant: str = "") -> str:
    return run_name(spec.env_name, spec.policy_name, spec.transform + variant, spec.seed, spec.test.mode)


@dataclass(frozen=True)
class Prepared:
    """One size of a cell or of a re-run, ready to test: the spec it was resolved to, its data
    and files, the test it makes there, and what its run records beside the cell's params."""

    spec: CellSpec
    data: Labelled
    inputs: Inputs
    test: TestSpec
    extra: dict = field(default_factory=dict)


#: How a cell or re-run gets its data at one planned size; None: no test is possible there.
Prepare = Callable[[CellSpec], Prepared | None]


def run_cell(spec: CellSpec, where: Where) -> list[CellSummary]:
    summaries = []
    done = _finished(where, spec.key, variant_name(spec))
    loaded: tuple[Labelled, Inputs] | None = None
    if done is None:
        first = _raw(spec)
        loaded = first.data, first.inputs
        result = _record(where, spec.key, "", (spec, *spec.looks), _raw, first)
        done = CellSummary(variant_name(spec), result.verdict, result.test.accuracy, "ran", result.n_traj)
    summaries.append(done)
    # The re-runs start at the size that decided the cell, and may grow from there (data.max_traj).
    at = next((i for i, look in enumerate(spec.looks, 1) if look.source.n_traj == done.n_traj), 0)
    sizes, loaded = (spec, *spec.looks)[at:], loaded if at == 0 else None
    for variant in reruns(sizes[0], done.verdict):
        rerun = _intervened_rerun(sizes, where) if variant == INTERVENED else _matched_rerun(sizes, where, loaded)
        if rerun is not None:
            summaries.append(rerun)
    return summaries


def rerun_key(sizes: tuple[CellSpec, ...], key: str) -> str:
    """A re-run's key: ``key`` (its first size's) where it is one test at the whole level, as
    with no ``data.max_traj``; else that and its plan, the sizes it may grow to and each size's
    share of the level, so that it is never confused with a re-run planned otherwise."""
    if len(sizes) == 1 and sizes[0].test.look_share == 1.0:
        return key
    return content_hash({"rerun": key, "sizes": [s.source.n_traj for s in sizes],
                         "shares": [s.test.look_share for s in sizes]})


def reruns(spec: CellSpec, verdict: str) -> tuple[str, ...]:
    """The re-runs a cell gets once it reads ``verdict``: ``@intervened`` if it is confounded
    and can be re-simulated; ``@matched`` if matching is on, or is auto and the cell is
    confounded with no interventional re-run to answer it (recorded data, or
    ``control.intervene=off``)."""
    intervened = verdict == CONFOUNDED and spec.intervened is not None
    matched = spec.matching == "on" or (spec.matching == "auto" and verdict == CONFOUNDED and not intervened)
    return tuple(v for v, wanted in ((INTERVENED, intervened), (MATCHED, matched)) if wanted)


def _raw(spec: CellSpec) -> Prepared:
    """The raw cell at one planned size."""
    return Prepared(spec, *_labelled(spec), spec.test)


def _intervened(spec: CellSpec) -> Prepared:
    """The cell at one planned size, interventionally: class 1 re-simulated from g applied to
    that size's starts, on its own splits and labels (stages/intervene)."""
    assert spec.intervened is not None, "reruns() asks for @intervened only where it can run"
    rerun = replace(spec, labels=spec.intervened)
    return Prepared(rerun, *_labelled(rerun), replace(spec.test, mode=INTERVENTIONAL))


def _intervened_rerun(sizes: tuple[CellSpec, ...], where: Where) -> CellSummary:
    """The confounded cell again, interventionally, so both classes start alike, from the
    first of ``sizes`` (the size that decided it) and growing through the rest."""
    spec = sizes[0]
    name, key = variant_name(spec, INTERVENED), rerun_key(sizes, spec.intervened_key)
    done = _finished(where, key, name)
    if done is not None:
        return done
    result = _record(where, key, INTERVENED, sizes, _intervened)
    return CellSummary(name, result.verdict, result.test.accuracy, "ran", result.n_traj)


def _matched(spec: CellSpec, loaded: tuple[Labelled, Inputs] | None = None) -> Prepared | None:
    """The cell at one planned size, on the trajectories whose starts both classes share; None
    where no matched test is possible there. ``loaded``: that size's data, if already read."""
    data, inputs = loaded or _labelled(spec)
    name = variant_name(spec, MATCHED)
    try:
        matched = matched_subset(data, spec.labels.schema, list(spec.init_support), spec.seed)
    except DataError as e:
        # Not a failure of the run: the transform moves starts where no original start is.
        log.warning("%s: no matched test is possible: %s", name, e)
        return None
    if matched.trajs.n_traj == data.trajs.n_traj:
        log.warning("%s: every start already lies in init_support, so the confound is in fields it does not "
                    "cover; a matched test would repeat the raw one", name)
        return None
    log.info("%s: matched initial states keep %d of %d trajectories", variant_name(spec), matched.trajs.n_traj,
             data.trajs.n_traj)
    return Prepared(spec, matched, inputs, spec.test,
                    {"matched_from": data.trajs.n_traj, "n_traj_matched": matched.trajs.n_traj})


def _matched_rerun(sizes: tuple[CellSpec, ...], where: Where, loaded: tuple[Labelled, Inputs] | None
                   ) -> CellSummary | None:
    """The confounded cell again, on the trajectories whose starts both classes share, from the
    first of ``sizes`` and growing through the rest.

    ``loaded`` is the first size's labelled data if the raw cell just ran (else it is read back)."""
    spec = sizes[0]
    name, key = variant_name(spec, MATCHED), rerun_key(sizes, spec.matched_key)
    if not spec.init_support:
        log.warning("%s: initial states differ but env %s declares no init_support to match on", variant_name(spec), spec.env_name)
        return None
    done = _finished(where, key, name)
    if done is not None:
        return done
    first = _matched(spec, loaded)
    if first is None:
        return None
    result = _record(where, key, MATCHED, sizes, _matched, first)
    return CellSummary(name, result.verdict, result.test.accuracy, "ran", result.n_traj)


def _labelled(spec: CellSpec) -> tuple[Labelled, Inputs]:
    """The cell's labelled dataset (made, with its rollout, if missing) and the files it came
    from, as the run's dataset inputs (context: path, content hash, profile)."""
    source = spec.source
    rollout_file = ensure_trajectories(source)
    labelled_file = ensure_labelled(spec.labels, rollout_file, source.key)
    data = read_labelled(labelled_file, spec.labels.schema)
    inputs = {
        "rollout": (rollout_file, source.key, {"env": spec.env_name, "policy": spec.policy_name}),
        "labelled": (labelled_file, spec.labels.key, {"transform": spec.transform, "n_traj": data.trajs.n_traj,
                                                      "n_rows": data.trajs.n_rows}),
    }
    if isinstance(source, MinariSpec):  # the dataset itself, under its Minari ID
        inputs["minari"] = (dataset_dir(source.dataset_id), source.digest,
                            {"name": source.dataset_id, "minari_id": source.dataset_id, "format": "minari"})
    return data, inputs


def _tested(spec: CellSpec, data: Labelled, inputs: Inputs, variant: str, test: TestSpec,
            transform_name: str) -> CellResult:
    """The tests on ``data`` and the planted control of its source (its verdict needs both)."""
    with progress_bar() as bar:
        # Counted in gradient steps: training may stop early, after its min_steps floor.
        task = bar.add_task(f"train {transform_name}", total=test.discriminator.max_steps)
        result = run_tests(data, spec.labels.schema, test, on_epoch=lambda step, *_: bar.update(task, completed=step))
    # The power this cell's "symmetric" would need: shared by every cell of this source (a
    # matched cell's data is smaller, so it gets its own, at its sizes; an intervened one keeps
    # every trajectory of the cell).
    result.sensitivity = ensure_sensitivity(spec.sensitivity, spec.test, inputs["rollout"][0], spec.source.key,
                                            like=data if variant == MATCHED else None)
    return result


def _finished(where: Where, key: str, name: str) -> CellSummary | None:
    """A summary if this cell already finished here (skip) or in an earlier sweep (reuse)."""
    tracker, parent_id = where.tracker, where.parent_id
    runs = tracker.find_cell(where.experiment_id, key)
    finished = [r for r in runs if r.info.status == "FINISHED"]
    mine = [r for r in runs if r.data.tags.get(PARENT_TAG) == parent_id]
    tracker.mark_stale(mine)
    here = [r for r in finished if r.data.tags.get(PARENT_TAG) == parent_id]
    if here:
        r = here[0]
        log.info("%s: already finished in this sweep (run %s), skipping", name, r.info.run_id)
        return CellSummary(name, r.data.tags.get(VERDICT, "?"), r.data.metrics.get("test_accuracy"), "skipped",
                           int(r.data.params.get("n_traj", 0)))
    if finished:
        r = finished[0]
        new_id = tracker.reuse_cell(r, where.experiment_id, parent_id)
        log.info("%s: inputs unchanged since run %s; reused its result as run %s", name, r.info.run_id, new_id)
        return CellSummary(name, r.data.tags.get(VERDICT, "?"), r.data.metrics.get("test_accuracy"), "reused",
                           int(r.data.params.get("n_traj", 0)))
    return None


def _record(where: Where, key: str, variant: str, sizes: tuple[CellSpec, ...], prepare: Prepare,
            first: Prepared | None = None) -> CellResult:
    """Test the cell (or re-run) inside its MLflow run, which records the result or the failure:
    at the first of ``sizes`` (``first``, if its data is already read), and, while it stays
    inconclusive or underpowered, at each larger one (data.max_traj, sweep/looks).

    A re-run's test (``@intervened``: the interventional one) is what ``prepare`` gives; its run
    is still tagged with the cell's own mode, so the report counts it in the cell's Holm family
    and places it beside the cell, as a re-run of the same question."""
    spec = sizes[0]
    name = variant_name(spec, variant)
    transform_name = spec.transform + variant
    mode = spec.test.mode
    planned = at = first or prepare(spec)
    assert at is not None, "a re-run that cannot test its first size is not recorded"
    tags = cell_tags(spec.env_name, spec.policy_name, transform_name, spec.seed, key, spec.pool_key, mode)
    tags.update({DATA_HASH: at.inputs["rollout"][1], LABELLED_HASH: at.inputs["labelled"][1],
                 FRAME: frame_tag(spec.labels.schema.frame)})
    shown = display_name(spec.env_name, spec.policy_name, transform_name, spec.seed, mode)
    with where.tracker.cell_run(where.experiment_id, where.parent_id, shown, tags) as run:
        result = _tested(at.spec, at.data, at.inputs, variant, at.test, transform_name)
        for look in sizes[1:]:
            if not result.undecided_among(where.cells):
                break
            log.info("%s: %s among the sweep's %d cells at %d trajectories; rolling out %d", name,
                     result.verdict_among(where.cells), where.cells, at.data.trajs.n_traj, look.source.n_traj)
            bigger = prepare(look)
            if bigger is None:
                break
            at = bigger
            result = _tested(at.spec, at.data, at.inputs, variant, at.test, transform_name)
        data = at.data
        run.log(params={"env": spec.env_name, "policy": spec.policy_name, "transform": transform_name,
                        "seed": spec.seed, "n_traj": data.trajs.n_traj, **planned.spec.params,
                        "test.mode": planned.test.mode, **at.extra},
               # interventional modes: how the transformed starts fared (stages/intervene)
               # the share of the level the deciding size's p-values were tested at (1: one size);
               # the report divides the recomputed equivalence p by it
               metrics=dict(data.trajs.meta.get("starts") or {}) | {"look_share": at.test.look_share},
               # the data the verdict was decided on, when a larger size decided it
               tags={DATA_HASH: at.inputs["rollout"][1], LABELLED_HASH: at.inputs["labelled"][1]}
               if at is not planned else None)
        run.log_datasets(at.inputs)
        run.log_result(result, name, planned.spec.config_yaml)
    t, i = result.test, result.init
    init_txt = f", initial states {i.accuracy:.1%} on {result.init_field} ({i.verdict})" if i is not None else ""
    trees = next((d.result.accuracy for d in result.discriminators if d.name == "trees"), None)
    trees_txt = f", trees {100 * trees:.1f}%" if trees is not None else ""
    power = result.sensitivity
    power_txt = f", planted control detected rarity {power.detected:.3g}" if power is not None else ", no planted control"
    starts = data.trajs.meta.get("starts") or {}
    starts_txt = (f", transformed starts altered {starts['starts_altered_fraction']:.1%}, "
                  f"ended at once {starts['starts_ended_fraction']:.1%}") if starts else ""
    log.info("%s: %s, accuracy %.1f%% [%.1f, %.1f]%s, p=%.2g, n_test=%d%s%s%s", name, result.verdict.upper(),
             100 * t.accuracy, 100 * t.ci_low, 100 * t.ci_high, trees_txt, result.p_asymmetry, t.n, init_txt, power_txt,
             starts_txt)
    return result

