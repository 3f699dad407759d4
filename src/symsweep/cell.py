"""One cell of a sweep, end to end: validate, roll out, transform, discriminate, record.

This is what a Hydra job runs. It validates the transform against the schema before touching
any data, skips a cell that already finished under this sweep, reuses (without retraining) a
cell that finished identically in an earlier sweep, and otherwise runs and records it.
"""

from __future__ import annotations

import logging
import tempfile
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from symsweep.errors import DataError
from symsweep.plots import learning_curve
from symsweep.progress import progress_bar
from symsweep.schema import Schema
from symsweep.seeding import content_hash
from symsweep.stages.discriminate import CellResult, matched_subset, run_tests
from symsweep.stages.rollout import ensure_rollout
from symsweep.stages.transform import Labelled, ensure_labelled, read_labelled
from symsweep.systems import input_fingerprint, make_schema, plain
from symsweep.tracking import CELL_KEY, PARENT_TAG, POOL_KEY, VERDICT, Tracker, tracking_uri
from symsweep.transforms import Transform, parse_transform
from symsweep.verdict import CONFOUNDED

log = logging.getLogger(__name__)

MATCHED = "@matched"
#: The matched re-run's key variant: changes whenever the matching method does, so results of
#: an older method are never reused. "cem": coarsened exact matching on the start.
MATCHED_KEY = MATCHED + ":cem"


@dataclass
class CellSummary:
    name: str
    verdict: str
    accuracy: float | None
    status: str  # ran, skipped, reused


def validate(cfg: DictConfig) -> tuple[Schema, Transform]:
    """Everything that can be checked without data; raises SymsweepError with the reason."""
    schema = make_schema(cfg.env, cfg.policy)
    return schema, parse_transform(cfg.transform.spec, schema)


def cell_key(cfg: DictConfig, variant: str = "") -> str:
    """A hash of everything that decides the cell's result (not where it is logged)."""
    return content_hash(_cell_content(cfg, variant))


def pool_key(cfg: DictConfig) -> str:
    """The cell key without the seed: cells that share it are repeats the report may pool."""
    content = _cell_content(cfg, "")
    del content["seed"]
    return content_hash(content)


def _cell_content(cfg: DictConfig, variant: str) -> dict:
    return {
        "env": plain(cfg.env),
        "policy": plain(cfg.policy),
        "transform": cfg.transform.spec,
        "discriminator": {k: v for k, v in plain(cfg.discriminator).items() if k != "num_threads"},
        "data": {k: v for k, v in plain(cfg.data).items() if k != "rollout_workers"},  # same data for any
        "verdict": plain(cfg.verdict),
        "control": plain(cfg.control),
        "seed": int(cfg.seed),
        "inputs": input_fingerprint(cfg),
        "variant": variant,
    }


def run_cell(cfg: DictConfig, experiment_id: str, parent_id: str | None) -> list[CellSummary]:
    schema, transform = validate(cfg)
    tracker = Tracker(tracking_uri(cfg.mlflow.tracking_uri))
    summaries = []
    key = cell_key(cfg)
    done = _finished(tracker, experiment_id, key, parent_id, cell_name(cfg))
    data: Labelled | None = None
    if done is not None:
        summaries.append(done)
        verdict = done.verdict
    else:
        data, params = _labelled(cfg, schema, transform)
        result = _record(tracker, cfg, experiment_id, parent_id, key, transform.spec, data, schema, params)
        verdict = result.verdict
        summaries.append(CellSummary(cell_name(cfg), verdict, result.test.accuracy, "ran"))
    mode = cfg.control.matching
    if mode == "on" or (mode == "auto" and verdict == CONFOUNDED):
        support = cfg.env.get("init_support")
        if not support:
            log.warning("%s: initial states differ but env %s declares no init_support to match on", cell_name(cfg), cfg.env.name)
            return summaries
        mkey = cell_key(cfg, MATCHED_KEY)
        mdone = _finished(tracker, experiment_id, mkey, parent_id, cell_name(cfg, MATCHED))
        if mdone is not None:
            summaries.append(mdone)
            return summaries
        if data is None:
            data, _ = _labelled(cfg, schema, transform)
        try:
            matched = matched_subset(data, schema, list(plain(support)), int(cfg.seed))
        except DataError as e:
            # Not a failure of the run: the transform moves starts where no original start is.
            log.warning("%s: no matched test is possible: %s", cell_name(cfg, MATCHED), e)
            return summaries
        if matched.trajs.n_traj == data.trajs.n_traj:
            log.warning("%s: every start already lies in init_support, so the confound is in fields it does not "
                        "cover; a matched test would repeat the raw one", cell_name(cfg, MATCHED))
            return summaries
        log.info("%s: matched initial states keep %d of %d trajectories", cell_name(cfg), matched.trajs.n_traj, data.trajs.n_traj)
        mres = _record(
            tracker, cfg, experiment_id, parent_id, mkey, transform.spec + MATCHED, matched, schema,
            {"matched_from": data.trajs.n_traj, "n_traj_matched": matched.trajs.n_traj},
        )
        summaries.append(CellSummary(cell_name(cfg, MATCHED), mres.verdict, mres.test.accuracy, "ran"))
    return summaries


def _labelled(cfg: DictConfig, schema: Schema, transform: Transform) -> tuple[Labelled, dict]:
    """The cell's labelled dataset (made, with its rollout, if missing) and its provenance."""
    rollout_file, rollout_key = ensure_rollout(cfg)
    labelled_file, labelled_key = ensure_labelled(cfg, rollout_file, rollout_key, schema, transform)
    params = {"rollout_file": rollout_file, "data_hash": rollout_key, "labelled_hash": labelled_key}
    return read_labelled(labelled_file, schema), params


def cell_tags(cfg: DictConfig, key: str, transform_name: str | None = None) -> dict[str, str]:
    """The tags the report groups by, and the key that reruns look cells up by."""
    return {
        CELL_KEY: key,
        "symsweep.env": cfg.env.name,
        "symsweep.policy": cfg.policy.name,
        "symsweep.transform": transform_name or str(cfg.transform.spec),
        "symsweep.seed": str(cfg.seed),
        POOL_KEY: pool_key(cfg),
    }


def cell_name(cfg: DictConfig, variant: str = "") -> str:
    return f"{cfg.env.name}/{cfg.policy.name}/{cfg.transform.spec}{variant}/seed{cfg.seed}"


def _finished(tracker: Tracker, experiment_id: str, key: str, parent_id: str | None, name: str) -> CellSummary | None:
    """A summary if this cell already finished here (skip) or in an earlier sweep (reuse)."""
    runs = tracker.find_cell(experiment_id, key)
    finished = [r for r in runs if r.info.status == "FINISHED"]
    mine = [r for r in runs if r.data.tags.get(PARENT_TAG) == parent_id]
    tracker.mark_stale(mine)
    here = [r for r in finished if r.data.tags.get(PARENT_TAG) == parent_id]
    if here:
        r = here[0]
        log.info("%s: already finished in this sweep (run %s), skipping", name, r.info.run_id)
        return CellSummary(name, r.data.tags.get(VERDICT, "?"), r.data.metrics.get("test_accuracy"), "skipped")
    if finished:
        r = finished[0]
        new_id = tracker.reuse_cell(r, experiment_id, parent_id)
        log.info("%s: inputs unchanged since run %s; reused its result as run %s", name, r.info.run_id, new_id)
        return CellSummary(name, r.data.tags.get(VERDICT, "?"), r.data.metrics.get("test_accuracy"), "reused")
    return None


def _record(
    tracker: Tracker,
    cfg: DictConfig,
    experiment_id: str,
    parent_id: str | None,
    key: str,
    transform_name: str,
    data: Labelled,
    schema: Schema,
    extra_params: dict,
) -> CellResult:
    name = cell_name(cfg, transform_name[len(str(cfg.transform.spec)):])
    with tracker.cell_run(experiment_id, parent_id, name, cell_tags(cfg, key, transform_name)) as run:
        run.log(
            params={
                "env": cfg.env.name,
                "policy": cfg.policy.name,
                "transform": transform_name,
                "seed": cfg.seed,
                "n_traj": data.trajs.n_traj,
                **{f"discriminator.{k}": v for k, v in plain(cfg.discriminator).items()},
                **{f"verdict.{k}": v for k, v in plain(cfg.verdict).items()},
                **extra_params,
            }
        )
        with progress_bar() as bar:
            task = bar.add_task(f"train {transform_name}", total=int(cfg.discriminator.max_epochs))
            result = run_tests(data, schema, cfg, int(cfg.seed),
                               on_epoch=lambda epoch, *_: bar.update(task, completed=epoch + 1))
        t, i, h = result.test, result.init, result.history
        metrics = {
            "test_accuracy": t.accuracy,
            "ci_low": t.ci_low,
            "ci_high": t.ci_high,
            "p_value": t.p_value,
            "n_test": t.n,
            "n_train": result.n_train,
            "best_epoch": h.best_epoch,
        }
        tags_out = {VERDICT: result.verdict, "symsweep.test_verdict": t.verdict}
        if i is not None:
            metrics.update(init_accuracy=i.accuracy, init_ci_low=i.ci_low, init_ci_high=i.ci_high, init_p_value=i.p_value)
            tags_out["symsweep.init_verdict"] = i.verdict
            tags_out["symsweep.init_field"] = result.init_field
        run.log(metrics=metrics, tags=tags_out,
                steps={"train_loss": h.train_loss, "val_loss": h.val_loss, "val_accuracy": h.val_accuracy})
        with tempfile.TemporaryDirectory() as tmp:
            cfg_file = Path(tmp) / "config.yaml"
            cfg_file.write_text(OmegaConf.to_yaml(cfg, resolve=True))
            run.artifact(cfg_file)
            run.artifact(learning_curve(h, name, Path(tmp) / "learning_curve.png"))
    init_txt = f", initial states {i.accuracy:.1%} on {result.init_field} ({i.verdict})" if i is not None else ""
    log.info("%s: %s, accuracy %.1f%% [%.1f, %.1f], p=%.2g, n_test=%d%s", name, result.verdict.upper(),
             100 * t.accuracy, 100 * t.ci_low, 100 * t.ci_high, t.p_value, t.n, init_txt)
    return result
