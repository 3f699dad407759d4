"""Time to verdict: the quick sweep end to end through symsweep, against a naive training loop.

What each side does
-------------------
(a) **symsweep**: ``python -m symsweep +experiment=quick -m`` in a fresh directory with its
    own MLflow sqlite store, timed from the command's start to its exit (a subprocess). That is everything
    the README's table needs: the billiard rollout (10,000 trajectories), the nine labelled
    datasets, per cell the GRU and the gradient-boosted trees with every statistic, the
    initial-state control (a GRU on all fields and one per field), the planted-violation
    control (once per source, again for the matched subset), the matched re-run of the
    confounded translation, MLflow logging of every run and artifact, and the report.

(b) **the naive peer**, written here: what a user reproducing the paper's test would write.
    For each of the same labelled datasets (the nine files symsweep writes, made beforehand
    in a directory of its own by symsweep's rollout and transform stages, untimed, and the
    matched subset of translate_x that symsweep re-runs; read with symsweep's reader, the
    same fed features; the benchmark checks that the file names, which are content hashes,
    are the ones symsweep wrote), it
    standardises on the train split, then trains the paper's model, Linear(n -> 8),
    GRU(8 -> 32), max-pool over time, Linear(32 -> 1), with Adam (lr 3e-3) and BCE through a
    ``torch.utils.data.DataLoader`` (batch 128, shuffled), for a fixed number of epochs, with
    no validation and no early stopping, and scores the test split once. Its verdict is the
    paper's rule on that accuracy: the binomial interval inside 0.5 +- margin is symmetric,
    p < alpha asymmetric, else inconclusive (``symsweep.verdicts.rule.decide``). It is timed from
    reading the first file to the last verdict. It has no trees, no controls, no MLflow.

The epoch count is the smallest fixed one at which the naive verdicts match symsweep's
(``--search`` finds it: one run per dataset to the largest count, the test scored at each
count, which gives exactly the verdicts a run of that many epochs gives, since the path is
the same). The one hard cell is the matched translation (2,116 training trajectories at the
quick sweep's size), which the GRU needs hundreds of gradient steps to separate (docs/benchmarks.md#discriminator-schedule);
a fixed epoch count has to give every cell what the hardest one needs. A confounded cell
matches an asymmetric naive verdict: the naive loop has no initial-state control, it sees the
difference without knowing that it lies in the starts.

Both sides get the same cores: ``--jobs`` joblib jobs for symsweep (one torch thread each)
and ``--jobs`` torch threads for the naive loop. With ``--jobs 1`` on a machine with two or
more cores the two sides run at the same time, one core each, so that a shared machine's
load falls on both alike; otherwise one after the other. The ratio is symsweep's wall time
over the naive peer's; the issue's target is <= 0.5 on the 2-core machine this was written
on.

Usage::

    python benchmarks/sweep.py [--epochs 8] [--jobs 1] [--workdir DIR]
    python benchmarks/sweep.py --search 4,6,8,10,12,14,16,20,30 --workdir DIR --reuse   # pick --epochs

The last line printed is ``ratio: 0.xx (target <= 0.5)``. It reports; it does not gate.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.utils.data import DataLoader, TensorDataset

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src"), str(ROOT)]

from timed_sweep import TimedSweep  # noqa: E402 (beside this script)

from symsweep.data.labelled import TEST, TRAIN, Labelled  # noqa: E402
from symsweep.stages.matching import matched_subset  # noqa: E402
from symsweep.stages.rollout import ensure_trajectories  # noqa: E402
from symsweep.stages.transform import ensure_labelled, read_labelled  # noqa: E402
from symsweep.sweep.systems import resolve_cell  # noqa: E402
from symsweep.verdicts.inputs import padded_features  # noqa: E402
from symsweep.verdicts.rule import ASYMMETRIC, CONFOUNDED, decide  # noqa: E402
from tests.helpers.config import compose_config  # noqa: E402

TRANSFORMS = ("identity", "c2", "c3", "c4", "c8", "rotate", "reflect_x", "reflect_y", "translate_x")
MATCHED = "translate_x@matched"
#: The smallest count of the search grid (4, 6, 8, .. 16, 20, 30) at which every naive verdict
#: matches symsweep's on the quick sweep's 10,000 trajectories: the strongest fair peer
#: (docs/benchmarks.md#sweep-benchmark). At 6 and below the matched translation reads chance.
#: (At 5,000 trajectories it was 16: the matched cell needs a number of steps, not of epochs.)
EPOCHS = 8
BATCH, LR, TARGET = 128, 3e-3, 0.5


class PaperGRU(nn.Module):
    """The paper's discriminator, written out plainly."""

    def __init__(self, n_features: int) -> None:
        super().__init__()
        self.embed = nn.Linear(n_features, 8)
        self.gru = nn.GRU(8, 32, batch_first=True)
        self.head = nn.Linear(32, 1)

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        h, _ = self.gru(self.embed(x))
        h = h.masked_fill(~mask.unsqueeze(-1), float("-inf"))
        return self.head(h.amax(dim=1)).squeeze(-1)


@dataclass
class Dataset:
    name: str
    x: np.ndarray  # (n, T, F) fed features
    mask: np.ndarray  # (n, T) real steps
    data: Labelled


def labels_spec(name: str, data_dir: Path):
    """The cell's resolved spec, with its data under ``data_dir``."""
    return resolve_cell(compose_config("+experiment=quick", f"transform={name.removesuffix('@matched')}",
                                       f"paths.data={data_dir}"))


def prepare(data_dir: Path) -> list[str]:
    """The nine labelled files, made with symsweep's own stages (untimed); their names."""
    names = []
    for t in TRANSFORMS:
        spec = labels_spec(t, data_dir)
        names.append(ensure_labelled(spec.labels, ensure_trajectories(spec.source), spec.source.key).name)
    return names


def load(name: str, data_dir: Path) -> Dataset:
    """The labelled dataset symsweep tests for ``name``, read from ``data_dir``."""
    spec = labels_spec(name, data_dir)
    schema = spec.labels.schema
    data = read_labelled(spec.labels.path, schema)
    if name.endswith("@matched"):
        data = matched_subset(data, schema, list(spec.init_support), spec.seed)
    x, lengths = padded_features(data.trajs, schema)
    return Dataset(name, x, np.arange(x.shape[1])[None, :] < lengths[:, None], data)


def naive_run(ds: Dataset, epochs: list[int], seed: int, margin: float, alpha: float,
              confidence: float) -> dict[int, tuple[float, str]]:
    """Train for max(epochs) epochs; the test accuracy and verdict after each count in ``epochs``."""
    tr, te = ds.data.split == TRAIN, ds.data.split == TEST
    rows = ds.x[tr][ds.mask[tr]]
    mean, std = rows.mean(axis=0), rows.std(axis=0)
    std[std < 1e-8] = 1.0

    def tensors(m: np.ndarray) -> tuple[torch.Tensor, ...]:
        x = ((ds.x[m] - mean) / std).astype(np.float32)
        return torch.from_numpy(x), torch.from_numpy(ds.mask[m]), torch.from_numpy(ds.data.label[m].astype(np.float32))

    torch.manual_seed(seed)
    model = PaperGRU(ds.x.shape[-1])
    opt = torch.optim.Adam(model.parameters(), lr=LR)
    loss_fn = nn.BCEWithLogitsLoss()
    loader = DataLoader(TensorDataset(*tensors(tr)), batch_size=BATCH, shuffle=True,
                        generator=torch.Generator().manual_seed(seed))
    x_te, m_te, y_te = tensors(te)
    out = {}
    for epoch in range(1, max(epochs) + 1):
        model.train()
        for xb, mb, yb in loader:
            opt.zero_grad()
            loss_fn(model(xb, mb), yb).backward()
            opt.step()
        if epoch in epochs:
            model.eval()
            with torch.no_grad():
                correct = int(((model(x_te, m_te) > 0) == (y_te > 0.5)).sum())
            result = decide(correct, len(y_te), margin, alpha, confidence)
            out[epoch] = (result.accuracy, result.verdict)
    return out


def symsweep_rows(workdir: Path) -> dict[str, tuple[float, str]]:
    """transform -> (GRU accuracy, verdict) from the sweep's table.csv."""
    with open(workdir / "outputs" / "quick" / "table.csv") as f:
        return {r["transform"]: (float(r["accuracy"]), r["verdict"]) for r in csv.DictReader(f)}


def same(symsweep_verdict: str, naive_verdict: str) -> bool:
    """Equal, or confounded against asymmetric (the naive loop has no initial-state control)."""
    return naive_verdict == symsweep_verdict or (symsweep_verdict == CONFOUNDED and naive_verdict == ASYMMETRIC)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--epochs", type=int, default=EPOCHS, help=f"the naive peer's fixed epoch count (default {EPOCHS})")
    p.add_argument("--jobs", type=int, default=1, help="symsweep's joblib jobs, and the naive loop's torch threads")
    p.add_argument("--workdir", type=Path, help="run here (kept) instead of a temporary directory")
    p.add_argument("--reuse", action="store_true", help="do not run symsweep: use --workdir's finished sweep (no ratio)")
    p.add_argument("--search", help="comma-separated epoch counts: print the naive verdicts at each, no timing")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    if args.reuse and args.workdir is None:
        p.error("--reuse needs --workdir")
    tmp = None if args.workdir else tempfile.TemporaryDirectory(prefix="symsweep-bench-")
    workdir = (args.workdir or Path(tmp.name)).resolve()
    workdir.mkdir(parents=True, exist_ok=True)
    print(f"workdir {workdir}, jobs {args.jobs}, torch {torch.__version__}, {os.cpu_count()} CPUs")

    cfg = compose_config("+experiment=quick")
    rule = (float(cfg.verdict.margin), float(cfg.verdict.alpha), float(cfg.verdict.confidence))
    grid = sorted({int(e) for e in args.search.split(",")}) if args.search else [args.epochs]
    # The naive side's labelled files (made by symsweep's stages; --reuse reads those of an
    # earlier run in the same --workdir).
    symsweep_s, data_dir, sweep = math.nan, workdir / "naive-data", None
    if args.reuse and not data_dir.is_dir():
        p.error(f"--reuse: {data_dir} is missing; run once without --reuse in --workdir {workdir}")
    if not args.reuse:
        made = prepare(data_dir)
        (workdir / "sweep").mkdir(exist_ok=True)
        sweep = TimedSweep(workdir / "sweep", ROOT / "src", ["+experiment=quick", f"hydra.launcher.n_jobs={args.jobs}",
                                                             f"data.rollout_workers={args.jobs}"], log="symsweep.log")
        side_by_side = args.jobs == 1 and (os.cpu_count() or 1) >= 2
        print(f"symsweep started ({'side by side with the naive peer' if side_by_side else 'alone, first'})", flush=True)
        if not side_by_side:
            symsweep_s = sweep.wait()

    torch.set_num_threads(args.jobs)
    t0 = time.perf_counter()
    naive = {name: naive_run(load(name, data_dir), grid, args.seed, *rule) for name in (*TRANSFORMS, MATCHED)}
    naive_s = time.perf_counter() - t0

    if sweep is not None:
        symsweep_s = sweep.wait()
        print(f"symsweep: {symsweep_s:.1f} s (python -m symsweep +experiment=quick -m, fresh directory)")
        theirs_files = sorted(p.name for p in (workdir / "sweep" / "data" / "labelled").rglob("*.parquet"))
        if sorted(made) != theirs_files:
            raise SystemExit(f"the naive peer's labelled files differ from symsweep's: {sorted(made)} vs {theirs_files}")
        print("same labelled files as symsweep's (content-hashed names): yes")
    theirs = symsweep_rows(workdir / "sweep")

    if args.search:
        print("naive verdicts by epoch count (symsweep's in the first column; * differs):")
        print(f"{'transform':<22}{'symsweep':>24}" + "".join(f"{e:>16}" for e in grid))
        for name, by_epoch in naive.items():
            acc, verdict = theirs[name]
            cells = "".join(f"{100 * a:7.1f} {v[:5]:<5}{' ' if same(verdict, v) else '*':>3}"
                            for a, v in (by_epoch[e] for e in grid))
            print(f"{name:<22}{100 * acc:>11.1f} {verdict:<12}{cells}")
        ok = [e for e in grid if all(same(theirs[n][1], naive[n][e][1]) for n in naive)]
        print(f"epoch counts at which every verdict matches: {ok or 'none'}")
        return 0

    print(f"{'transform':<22}{'symsweep':>22}{'naive':>22}")
    for name, by_epoch in naive.items():
        (acc, verdict), (nacc, nverdict) = theirs[name], by_epoch[args.epochs]
        flag = "" if same(verdict, nverdict) else "   <- differs"
        print(f"{name:<22}{100 * acc:>8.1f} {verdict:<13}{100 * nacc:>8.1f} {nverdict:<13}{flag}")
    matched = all(same(theirs[n][1], naive[n][args.epochs][1]) for n in naive)
    print(f"verdicts {'the same' if matched else 'DIFFER'} (confounded reads as asymmetric without a start control)")
    print(f"naive peer: {naive_s:.1f} s ({args.epochs} epochs per dataset, DataLoader, {args.jobs} thread(s))")
    if math.isfinite(symsweep_s):
        print(f"symsweep: {symsweep_s:.1f} s, naive peer: {naive_s:.1f} s")
        print(f"ratio: {symsweep_s / naive_s:.2f} (target <= {TARGET})")
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
