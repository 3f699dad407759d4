"""How many test trajectories a cell needs before it reads asymmetric: the paper's rule
(the GRU's accuracy alone, binomial p < alpha), the GRU's three statistics (accuracy, AUC,
tail count; Bonferroni), and symsweep's (six statistics of two discriminators), side by side
on the same trained models.

Each discriminator is trained once on the cell's full train split. Then, for growing test
sizes, the test split is subsampled (balanced, 40 draws per size) and both rules are applied
to the cached scores, without retraining. For each size it prints how often each rule
detected the asymmetry, and at the end the smallest size at which each detects it in at least
80% of draws.

Usage::

    python benchmarks/power.py [hydra overrides of one cell, e.g. +experiment=quick transform=rotate]

The cell's labelled data is made (or reused) under ``--data`` (default ``data/``). It reports;
it does not gate.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src"), str(ROOT)]

from symsweep.data.labelled import TEST  # noqa: E402
from symsweep.stages.discriminate import gru_scores, outcome, trees_scores  # noqa: E402
from symsweep.stages.matching import matched_subset  # noqa: E402
from symsweep.stages.rollout import ensure_trajectories  # noqa: E402
from symsweep.stages.transform import ensure_labelled, read_labelled  # noqa: E402
from symsweep.sweep.systems import resolve_cell  # noqa: E402
from symsweep.util.seeding import derive_seed, rng_for  # noqa: E402
from symsweep.verdicts.inputs import padded_features  # noqa: E402
from symsweep.verdicts.two_sample import bonferroni_min  # noqa: E402
from tests.helpers.config import compose_config  # noqa: E402

DRAWS, TARGET = 40, 0.8


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data")
    ap.add_argument("--matched", action="store_true", help="test the cell's matched subset")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    spec = resolve_cell(compose_config(f"paths.data={args.data}", *args.overrides))
    data = read_labelled(ensure_labelled(spec.labels, ensure_trajectories(spec.source), spec.source.key),
                         spec.labels.schema)
    if args.matched:
        data = matched_subset(data, spec.labels.schema, list(spec.init_support), spec.seed)
    x, lengths = padded_features(data.trajs, spec.labels.schema)
    labels = data.label[data.split == TEST]
    gru, _ = gru_scores(x, lengths, data, spec.test.discriminator, derive_seed(spec.seed, "train"))
    trees = trees_scores(x, lengths, data, spec.test.trees, derive_seed(spec.seed, "trees"))
    rule, alpha = spec.test.verdict, spec.test.verdict.alpha
    pos, neg = np.flatnonzero(labels == 1), np.flatnonzero(labels == 0)
    rng = rng_for(spec.seed, "power-benchmark")
    sizes = [n for n in (50, 100, 200, 400, 800, 1600, 3200) if n <= 2 * min(len(pos), len(neg))]
    first = {"paper (GRU accuracy)": None, "GRU, 3 statistics": None, "symsweep (6 statistics)": None}
    print(f"{spec.env_name}/{spec.policy_name}/{spec.transform}: n_test {len(labels)}, alpha {alpha}")
    print("n_test  paper  GRU-3  symsweep   (fraction of draws detected)")
    for n in sizes:
        hits = np.zeros(3)
        for d in range(DRAWS):
            idx = np.concatenate([rng.choice(pos, n // 2, replace=False), rng.choice(neg, n // 2, replace=False)])
            g = outcome("gru", gru[idx], labels[idx], rule, spec.seed + d)
            t = outcome("trees", trees[idx], labels[idx], rule, spec.seed + d)
            hits += [g.result.p_value < alpha, bonferroni_min(list(g.p_values.values())) < alpha,
                     bonferroni_min([*g.p_values.values(), *t.p_values.values()]) < alpha]
        rate = hits / DRAWS
        print(f"{n:6d}  {rate[0]:5.2f}  {rate[1]:5.2f}  {rate[2]:8.2f}")
        for name, r in zip(first, rate, strict=True):
            if first[name] is None and r >= TARGET:
                first[name] = n
    for name, n in first.items():
        print(f"{name}: detected in >= {TARGET:.0%} of draws from n_test = {n if n else '> ' + str(sizes[-1])}")


if __name__ == "__main__":
    main()
