"""Everything MLflow, in one place.

Layout: one MLflow experiment per ``+experiment``; one *parent* run per sweep; one *child*
run per cell (environment x policy x transform x seed), linked by ``mlflow.parentRunId``.
Children carry the cell's params, per-epoch curves, test metrics, the verdict as a tag, the
resolved config and a learning-curve PNG.

The UI is where users compare sweeps, so the runs are laid out for it: an experiment opens in
the model-training view (``mlflow.experimentKind``), run names start with what tells cells
apart (the transform), the verdict is also a metric (``verdict_code``, see
:data:`symsweep.verdicts.rule.VERDICT_CODES`) so it sorts and charts, every setting that decides a
cell is a flat param, the rollout and labelled files are the run's dataset inputs, and the
source tags (user, entry point, git commit) are those MLflow's own fluent API sets.

Runs are written through :class:`MlflowClient` with explicit run ids, never the fluent
"active run" global, so that jobs sharing a process (Hydra's basic launcher) cannot leak
state into each other. Each cell is identified by ``symsweep.cell_key``, a hash of everything
that determines its result; that is what makes reruns skip finished work.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mlflow.entities import Dataset, DatasetInput, InputTag, Metric, Param, RunTag
from mlflow.exceptions import MlflowException
from mlflow.tracking import MlflowClient
from mlflow.tracking.context.registry import resolve_tags
from mlflow.utils.mlflow_tags import MLFLOW_DATASET_CONTEXT, MLFLOW_RUN_NOTE

from symsweep.stages.discriminate import CellResult
from symsweep.stages.spec import OBSERVATIONAL
from symsweep.tracking.plots import learning_curve
from symsweep.verdicts.rule import FAILED, VERDICT_CODES

log = logging.getLogger(__name__)

PARENT_TAG = "mlflow.parentRunId"
CELL_KEY = "symsweep.cell_key"
POOL_KEY = "symsweep.pool_key"  # the cell key without the seed: repeats share it
SWEEP_KEY = "symsweep.sweep_key"
ROLE = "symsweep.role"
VERDICT = "symsweep.verdict"
ERROR = "symsweep.error"
REUSED_FROM = "symsweep.reused_from"
#: What a cell is: the report groups its rows by these.
ENV, POLICY, TRANSFORM, SEED = "symsweep.env", "symsweep.policy", "symsweep.transform", "symsweep.seed"
#: The trajectory test's own verdict, and the initial-state control's (and its most telling field).
#: The cell's test mode (observational, interventional, replay); runs without it are observational.
TEST_MODE = "symsweep.test"
TEST_VERDICT, INIT_VERDICT, INIT_FIELD = "symsweep.test_verdict", "symsweep.init_verdict", "symsweep.init_field"
PLANTED_FEATURE = "symsweep.planted_feature"  # the feature the planted-violation control used
STOP_REASON, DEVICE = "symsweep.stop_reason", "symsweep.device"  # why and where the GRU's training ended
FRAME = "symsweep.frame"  # the frame the cell's transforms act in (symsweep.groups places them by it)
GROUP_AXIS = "group_axis"  # a search's parent param: the axis it found, which its groups turn about (groups.md)
#: The content hashes of a cell's rollout and labelled files (also the digests of its inputs).
DATA_HASH, LABELLED_HASH = "symsweep.data_hash", "symsweep.labelled_hash"
#: The command that ran a sweep (on its parent run).
COMMAND = "symsweep.command"
#: The tag MLflow 3's UI reads to open an experiment in its model-training view, not the GenAI one.
EXPERIMENT_KIND, MODEL_TRAINING = "mlflow.experimentKind", "custom_model_development"
#: MLflow's request limits per ``log_batch``.
_MAX_METRICS, _MAX_PARAMS, _MAX_TAGS = 1000, 100, 100


def run_name(env: str, policy: str, transform: str, seed: int, test: str = OBSERVATIONAL) -> str:
    """A cell's name in logs and summaries: its path, env/policy/transform[/test]/seed."""
    mode = "" if test == OBSERVATIONAL else f"/{test}"
    return f"{env}/{policy}/{transform}{mode}/seed{seed}"


def display_name(env: str, policy: str, transform: str, seed: int, test: str = OBSERVATIONAL) -> str:
    """A cell's MLflow run name: the transform first, so that the UI's cut-short names still
    tell cells apart (``c2 · billiard/random · s0``, ``c2 [replay] · billiard/random · s0``)."""
    mode = "" if test == OBSERVATIONAL else f" [{test}]"
    return f"{transform}{mode} · {env}/{policy} · s{seed}"


def cell_tags(env: str, policy: str, transform: str, seed: int, key: str, pool_key: str,
              test: str = OBSERVATIONAL) -> dict[str, str]:
    """The tags the report groups by, and the key that reruns look cells up by."""
    return {CELL_KEY: key, ENV: env, POLICY: policy, TRANSFORM: transform, SEED: str(seed), POOL_KEY: pool_key,
            TEST_MODE: test}


def tracking_uri(raw: str, root: Path | None = None) -> str:
    """Make a relative ``sqlite:///file.db`` absolute, so joblib workers all hit the same file."""
    prefix = "sqlite:///"
    if raw.startswith(prefix) and not raw[len(prefix) :].startswith("/"):
        return prefix + str(((root or Path.cwd()) / raw[len(prefix) :]).resolve())
    return raw


def ui_path(experiment_id: str) -> str:
    """The experiment's page in the MLflow UI, in the model-training view.

    MLflow 3.18 picks the view per browser (a GenAI / Model training toggle, GenAI until a user
    switches), not from the experiment's kind tag, so the link asks for it explicitly.
    """
    return f"#/experiments/{experiment_id}?workflowType=machine_learning"


def _experiment_note(name: str, experiment_id: str) -> str:
    return (f"symsweep sweeps of experiment `{name}`: one parent run per sweep, one child run per cell "
            f"(env x policy x transform x seed). [Open its runs]({ui_path(experiment_id)}) (the "
            f"\"Model training\" view).\n\nFilled by `python -m symsweep +experiment={name} -m`; "
            f"tables by `python -m symsweep.report {name}`; changes between sweeps by "
            f"`python -m symsweep.compare {name}`.\n\nSort or chart cells by the metric `verdict_code` "
            "(0 symmetric, 1 inconclusive, 2 confounded, 3 asymmetric, 4 failed).")


def source_tags() -> dict[str, str]:
    """The user, source and git tags MLflow's fluent ``start_run`` would set for this process."""
    return {k: str(v) for k, v in resolve_tags().items() if k.startswith("mlflow.")}


#: Errors a parallel writer can meet that a retry resolves: sqlite's one writer at a time, and
#: MLflow's get-or-create of a dataset, which is not atomic: two jobs logging the same rollout
#: file at once both try to insert it, and the loser's retry finds the winner's row.
_TRANSIENT = ("locked", "unique constraint failed: datasets")


def _retry(fn, *args, attempts: int = 8, **kwargs):
    """``fn(*args, **kwargs)``, retried with backoff on the transient errors of parallel jobs."""
    for i in range(attempts):
        try:
            return fn(*args, **kwargs)
        except MlflowException as e:
            if not any(t in str(e).lower() for t in _TRANSIENT) or i == attempts - 1:
                raise
            time.sleep(0.2 * 2**i)
    return None  # pragma: no cover


class Tracker:
    def __init__(self, uri: str) -> None:
        self.uri = uri
        self.client = MlflowClient(tracking_uri=uri)

    # --------------------------------------------------------------- experiments

    def ensure_experiment(self, name: str, artifact_root: Path | None = None) -> str:
        """Get or create the experiment. Call once before parallel jobs start: creation races.

        A tracking server keeps artifacts where it was told to (``--artifacts-destination``), so
        ``artifact_root`` only applies to a local store. The experiment is tagged to open in the
        model-training view and described with the command that fills it.
        """
        exp = self.client.get_experiment_by_name(name)
        if exp is None:
            remote = self.uri.startswith(("http://", "https://", "databricks"))
            location = (Path(artifact_root) / name).resolve().as_uri() if artifact_root and not remote else None
            try:
                experiment_id = self.client.create_experiment(name, artifact_location=location)
            except MlflowException:
                exp = self.client.get_experiment_by_name(name)
                if exp is None:
                    raise
                experiment_id = exp.experiment_id
        else:
            experiment_id = exp.experiment_id
        tags = exp.tags if exp is not None else {}
        if tags.get(EXPERIMENT_KIND) != MODEL_TRAINING:
            _retry(self.client.set_experiment_tag, experiment_id, EXPERIMENT_KIND, MODEL_TRAINING)
        if MLFLOW_RUN_NOTE not in tags:
            _retry(self.client.set_experiment_tag, experiment_id, MLFLOW_RUN_NOTE, _experiment_note(name, experiment_id))
        return experiment_id

    # --------------------------------------------------------------- parent runs

    def open_parent(self, experiment_id: str, sweep_key: str, name: str, params: dict[str, Any],
                    command: str = "") -> str:
        """Resume the unfinished parent run of this same sweep, or start a new one.

        A sweep that was interrupted (killed, or failed) is resumed under its old parent, so
        its finished cells stay where they are; a sweep that completed gets a fresh parent.
        """
        runs = self.client.search_runs(
            [experiment_id],
            filter_string=f"tags.`{SWEEP_KEY}` = '{sweep_key}' and tags.`{ROLE}` = 'sweep'",
            order_by=["attributes.start_time DESC"],
            max_results=1,
        )
        if runs and runs[0].info.status != "FINISHED":
            run_id = runs[0].info.run_id
            _retry(self.client.update_run, run_id, status="RUNNING")
            log.info("resuming interrupted sweep run %s", run_id)
            return run_id
        tags = {**source_tags(), SWEEP_KEY: sweep_key, ROLE: "sweep", COMMAND: command,
                MLFLOW_RUN_NOTE: f"Sweep started by `{command}`; its table appears here when it ends."}
        run = _retry(self.client.create_run, experiment_id, run_name=name, tags=tags)
        CellRun(self, run.info.run_id).log(params=params)
        return run.info.run_id

    def summarise_sweep(self, run_id: str, metrics: dict[str, float], note: str, files: list[Path]) -> None:
        """Put a sweep's outcome on its parent run: counts per verdict, its tables, a description."""
        run = CellRun(self, run_id)
        run.log(metrics=metrics, tags={MLFLOW_RUN_NOTE: note})
        for f in files:
            run.artifact(f)

    def close_parent(self, run_id: str, failed: bool) -> None:
        _retry(self.client.set_terminated, run_id, "FAILED" if failed else "FINISHED")

    def latest_parent(self, experiment_name: str) -> str | None:
        parents = self.parents(experiment_name, limit=1)
        return parents[0] if parents else None

    def parents(self, experiment_name: str, limit: int = 1000) -> list[str]:
        """The experiment's sweep (parent) run ids, newest first."""
        exp = self.client.get_experiment_by_name(experiment_name)
        if exp is None:
            return []
        runs = self.client.search_runs(
            [exp.experiment_id],
            filter_string=f"tags.`{ROLE}` = 'sweep'",
            order_by=["attributes.start_time DESC"],
            max_results=limit,
        )
        return [r.info.run_id for r in runs]

    def children(self, parent_id: str) -> list:
        parent = self.client.get_run(parent_id)
        return self.client.search_runs(
            [parent.info.experiment_id],
            filter_string=f"tags.`{PARENT_TAG}` = '{parent_id}'",
            max_results=50000,
        )

    # --------------------------------------------------------------- cells

    def find_cell(self, experiment_id: str, cell_key: str) -> list:
        return self.client.search_runs(
            [experiment_id],
            filter_string=f"tags.`{CELL_KEY}` = '{cell_key}'",
            order_by=["attributes.start_time DESC"],
        )

    def mark_stale(self, runs: list) -> None:
        """Runs left RUNNING by a killed job are not running any more: say so."""
        for r in runs:
            if r.info.status == "RUNNING":
                _retry(self.client.set_terminated, r.info.run_id, "KILLED")
                log.info("marked stale run %s KILLED", r.info.run_id)

    def reuse_cell(self, source, experiment_id: str, parent_id: str | None) -> str:
        """Record a finished cell from an earlier sweep under this sweep, without retraining."""
        tags = {**source_tags(), **{k: v for k, v in source.data.tags.items() if not k.startswith("mlflow.")}}
        tags[REUSED_FROM] = source.info.run_id
        if parent_id:
            tags[PARENT_TAG] = parent_id
        run = _retry(self.client.create_run, experiment_id, run_name=source.info.run_name, tags=tags)
        CellRun(self, run.info.run_id).log(params=source.data.params, metrics=source.data.metrics)
        _retry(self.client.set_terminated, run.info.run_id, "FINISHED")
        return run.info.run_id

    def record_failure(self, experiment_id: str, parent_id: str | None, name: str, tags: dict[str, str],
                       error: BaseException) -> None:
        """A FAILED child run for a cell that died before its own run was created."""
        all_tags = {**source_tags(), **tags, ROLE: "cell", ERROR: f"{type(error).__name__}: {error}"[:4000],
                    VERDICT: FAILED}
        if parent_id:
            all_tags[PARENT_TAG] = parent_id
        run = _retry(self.client.create_run, experiment_id, run_name=name, tags=all_tags)
        CellRun(self, run.info.run_id).log(metrics={"verdict_code": VERDICT_CODES[FAILED]})
        _retry(self.client.set_terminated, run.info.run_id, "FAILED")

    @contextlib.contextmanager
    def cell_run(
        self, experiment_id: str, parent_id: str | None, name: str, tags: dict[str, str]
    ) -> Iterator[CellRun]:
        """A child run that ends FINISHED, or FAILED with the reason, however the block exits."""
        all_tags = {**source_tags(), **tags, ROLE: "cell"}
        if parent_id:
            all_tags[PARENT_TAG] = parent_id
        run = _retry(self.client.create_run, experiment_id, run_name=name, tags=all_tags)
        cell = CellRun(self, run.info.run_id)
        try:
            yield cell
        except BaseException as e:
            reason = f"{type(e).__name__}: {e}"[:4000]
            with contextlib.suppress(Exception):
                cell.log(metrics={"verdict_code": VERDICT_CODES[FAILED]}, tags={ERROR: reason, VERDICT: FAILED})
                _retry(self.client.set_terminated, cell.run_id, "KILLED" if isinstance(e, KeyboardInterrupt) else "FAILED")
            raise
        else:
            _retry(self.client.set_terminated, cell.run_id, "FINISHED")


class CellRun:
    def __init__(self, tracker: Tracker, run_id: str) -> None:
        self.tracker, self.run_id = tracker, run_id

    def log(self, params: dict[str, Any] | None = None, metrics: dict[str, float] | None = None,
            tags: dict[str, str] | None = None, steps: dict[str, list[float]] | None = None,
            step_at: list[int] | None = None) -> None:
        """Batched writes (as few as MLflow's per-request limits allow): fewer sqlite
        transactions, so parallel jobs rarely contend. ``steps``' values are logged at the
        MLflow steps ``step_at`` (their indices when it is missing or of another length)."""
        now = int(time.time() * 1000)
        ms = [Metric(k, float(v), now, 0) for k, v in (metrics or {}).items() if v is not None and math.isfinite(float(v))]
        for k, values in (steps or {}).items():
            at = step_at if step_at is not None and len(step_at) == len(values) else range(len(values))
            ms += [Metric(k, float(v), now, int(i)) for i, v in zip(at, values, strict=True) if math.isfinite(float(v))]
        ps = [Param(k, str(v)[:6000]) for k, v in (params or {}).items()]
        ts = [RunTag(k, str(v)) for k, v in (tags or {}).items()]
        for i in range(max(-(-len(ms) // _MAX_METRICS), -(-len(ps) // _MAX_PARAMS), -(-len(ts) // _MAX_TAGS), 1)):
            _retry(self.tracker.client.log_batch, self.run_id,
                   metrics=ms[i * _MAX_METRICS : (i + 1) * _MAX_METRICS],
                   params=ps[i * _MAX_PARAMS : (i + 1) * _MAX_PARAMS],
                   tags=ts[i * _MAX_TAGS : (i + 1) * _MAX_TAGS])

    def log_datasets(self, datasets: dict[str, tuple[Path, str, dict[str, Any]]]) -> None:
        """The files a run read, as MLflow dataset inputs: ``context: (path, content hash, profile)``.

        Only a reference is logged (name, digest, source path, a small profile): the files stay
        where they are, and the digest is the same content hash that names them. A profile's
        ``name`` names the input (a Minari dataset's ID); else the file's name does.
        """
        inputs = [
            DatasetInput(
                Dataset(name=str(profile.get("name", Path(path).name)), digest=digest, source_type="local",
                        source=json.dumps({"uri": Path(path).resolve().as_uri()}), profile=json.dumps(profile)),
                tags=[InputTag(MLFLOW_DATASET_CONTEXT, context)],
            )
            for context, (path, digest, profile) in datasets.items()
        ]
        _retry(self.tracker.client.log_inputs, self.run_id, datasets=inputs)

    def artifact(self, path: Path) -> None:
        _retry(self.tracker.client.log_artifact, self.run_id, str(path))

    def log_result(self, result: CellResult, name: str, config_yaml: str) -> None:
        """A cell's outcome: test metrics, verdict tags, curves, its config and learning curve."""
        t, i, h = result.test, result.init, result.history
        metrics = {
            "test_accuracy": t.accuracy,
            "ci_low": t.ci_low,
            "ci_high": t.ci_high,
            "p_value": t.p_value,
            "n_test": t.n,
            "n_train": result.n_train,
            "best_step": h.best_step,
            "steps_run": h.steps[-1] if h.steps else 0,
            "initial_loss": h.initial_loss,
            "learned": float(result.learned),
            "folds": result.folds,
            "n_traj": result.n_traj,
            "folds_scored": result.folds_scored,
        }
        metrics.update(verdict_code=VERDICT_CODES[result.verdict], distance_from_chance=abs(t.accuracy - 0.5),
                       p_asymmetry=result.p_asymmetry, p_equivalence=result.p_equivalence)
        for d in result.discriminators:
            metrics.update({f"{d.name}_accuracy": d.result.accuracy, f"{d.name}_auc": d.scores.auc,
                            f"{d.name}_tail_count": d.scores.tail_count, f"{d.name}_tail_expected": d.scores.tail_expected,
                            f"{d.name}_p_equivalence": d.p_equivalence})
            metrics.update({f"p_{k}": v for k, v in d.p_values.items()})
        tags = {VERDICT: result.verdict, TEST_VERDICT: t.verdict, STOP_REASON: h.stop_reason, DEVICE: h.device}
        if result.sensitivity is not None:
            s = result.sensitivity
            metrics.update(planted_rarity=s.detected, planted_required=s.required,
                           **{f"planted_p_{r:g}": p for r, p in s.tried.items()})
            tags[PLANTED_FEATURE] = s.feature
        if i is not None:
            metrics.update(init_accuracy=i.accuracy, init_ci_low=i.ci_low, init_ci_high=i.ci_high, init_p_value=i.p_value)
            tags[INIT_VERDICT] = i.verdict
            tags[INIT_FIELD] = result.init_field
        self.log(metrics=metrics, tags=tags,
                 steps={"train_loss": h.train_loss, "val_loss": h.val_loss, "val_accuracy": h.val_accuracy},
                 step_at=h.steps)
        with tempfile.TemporaryDirectory() as tmp:
            cfg_file = Path(tmp) / "config.yaml"
            cfg_file.write_text(config_yaml)
            self.artifact(cfg_file)
            self.artifact(learning_curve(h, name, Path(tmp) / "learning_curve.png"))
