"""``python -m symsweep.evaluate +experiment=<name>``: how well each of a sweep's policies does its task.

A symmetry table says what a policy keeps of the physics; this says whether the policy is any
good, by the simulator's own task measures (``BatchedSim.episode_metrics``: the UAV's
target-reach rate, the pusher's success rate and final ball-to-target distance). Every
(env, policy) pair of the experiment's grid is rolled out for ``evaluate.n_episodes`` fresh
episodes, from a stream of its own (``seed``, "evaluate"), so the numbers are reproducible and
independent of the sweep's data. Means come with a 95% interval (Wilson for rates, normal
otherwise). Writes ``outputs/<experiment>/policies.{md,csv}``; ``training.png``, the trained
policies' curves from their records; and with ``evaluate.mirror=reflect_x`` (any fixed mirror
or half turn) ``mirrored_<env>.png``, each policy's paths from ``evaluate.n_paths`` starts and
from their mirror images (:mod:`symsweep.sweep.mirrored`).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
from omegaconf import DictConfig
from rich.console import Console

from symsweep.stages.simulate import simulate_rollout
from symsweep.sweep.grid import expand, hydra_context
from symsweep.sweep.mirrored import mirrored_paths
from symsweep.sweep.systems import make_policy, make_sim
from symsweep.tracking import plots, tables
from symsweep.train import ensure_policies
from symsweep.util.cli import run
from symsweep.util.seeding import rng_for
from symsweep.verdicts.rule import wilson_interval


def _summary(values: np.ndarray) -> tuple[float, float, float]:
    """Mean and 95% interval: Wilson for 0/1 rates, normal for anything else."""
    n = values.size
    mean = float(values.mean())
    if np.isin(values, (0.0, 1.0)).all():
        lo, hi = wilson_interval(int(values.sum()), n, 0.95)
        return mean, lo, hi
    half = 1.96 * float(values.std(ddof=1)) / math.sqrt(n) if n > 1 else math.nan
    return mean, mean - half, mean + half


def evaluate(cfg: DictConfig) -> dict[str, tuple[float, float, float]]:
    sim = make_sim(cfg.env)
    policy = make_policy(cfg.policy, sim)
    n = int(cfg.evaluate.n_episodes)
    ro = simulate_rollout(sim, policy, n, rng_for(int(cfg.seed), "evaluate"), int(cfg.data.rollout_batch), metrics=True)
    return {k: _summary(np.asarray(v, dtype=float)) for k, v in ro.episode_metrics.items()}


def main(argv: list[str]) -> int:
    with hydra_context():
        cfgs = expand(argv)
        ensure_policies(cfgs)
    seen: dict[tuple[str, str], DictConfig] = {}
    for cfg in cfgs:
        seen.setdefault((cfg.env.name, cfg.policy.name), cfg)
    rows = []
    for (env, policy), cfg in seen.items():
        for metric, (mean, lo, hi) in evaluate(cfg).items():
            rows.append({"env": env, "policy": policy, "metric": metric, "mean": mean, "ci_low": lo, "ci_high": hi,
                         "n_episodes": int(cfg.evaluate.n_episodes)})
    if not rows:
        print("these systems have no task measures (BatchedSim.episode_metrics)")
        return 0
    experiment = cfgs[0].experiment_name
    out = Path(cfgs[0].paths.outputs) / experiment
    header = list(rows[0])
    interval = [f"[{r['ci_low']:.3f}, {r['ci_high']:.3f}]" for r in rows]
    md = tables.markdown(("env", "policy", "metric", "mean", "95% interval", "episodes"),
                         ([r["env"], r["policy"], r["metric"], f"{r['mean']:.3f}", ci, r["n_episodes"]]
                          for r, ci in zip(rows, interval, strict=True)))
    tables.write_files(out, {"policies.csv": tables.csv_text(header, ([r[k] for k in header] for r in rows)),
                             "policies.md": md + "\n"})
    console = Console()
    console.print(tables.rich(f"{experiment}: policies on their task", ("env", "policy", "metric", "mean", "95% interval"),
                              ([r["env"], r["policy"], r["metric"], f"{r['mean']:.3f}", ci]
                               for r, ci in zip(rows, interval, strict=True)), right=("mean",)))
    console.print(f"written: {out}/policies.{{md,csv}}")
    for figure in _figures(seen, out):
        console.print(f"written: {figure}")
    return 0


def _figures(seen: dict[tuple[str, str], DictConfig], out: Path) -> list[Path]:
    """The trained policies' curves (from their records) and, with ``evaluate.mirror``, each
    env's paths from mirrored starts."""
    written = []
    curves = {}
    for (_, policy), cfg in seen.items():
        agent = cfg.policy.get("agent")
        record = Path(agent.path).with_suffix(".json") if agent is not None and agent.get("path") else None
        if record is not None and record.is_file():
            curve = json.loads(record.read_text()).get("curve")
            if curve:
                curves[policy] = curve
    if curves:
        metrics = sorted({k for c in curves.values() for p in c for k in p} - {"steps", "seconds"},
                         key=lambda k: (k != "return", k))
        written.append(plots.training_curves(curves, metrics, out / "training.png"))
    first = next(iter(seen.values()), None)
    mirror = None if first is None else first.evaluate.get("mirror")
    if mirror:
        by_env: dict[str, dict] = {}
        for (env, policy), cfg in seen.items():
            by_env.setdefault(env, {})[policy] = mirrored_paths(cfg, str(mirror), int(cfg.evaluate.n_paths))
        for env, paths in by_env.items():
            written.append(plots.mirrored_paths_plot(paths, out / f"mirrored_{env}.png"))
    return written


if __name__ == "__main__":
    run(main, sys.argv[1:])
