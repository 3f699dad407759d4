"""Old (epoch) against new (step) training schedule of the GRU discriminator, per cell.

What it measures
----------------
For each named cell it loads the cell's labelled dataset (made, with its rollout, if missing:
the same files a sweep caches under ``data/``), builds the fed features exactly as the sweep
does (:func:`symsweep.verdicts.inputs.padded_features`, train-split standardisation),
and for each schedule trains the trajectory discriminator once with the cell's training seed
and scores the held-out test split. Only the trajectory test is timed (not the initial-state
control). ``*@matched`` cells use the matched subset the sweep's re-run uses.

* ``old``: the epoch loop symsweep used before the step schedule (copied below from the
  project's own history: at most 60 epochs, patience 12 epochs, lr 3e-3, batch 128).
* ``new``: :class:`~symsweep.verdicts.discriminator.DiscriminatorConfig`'s defaults, which are
  ``conf/discriminator/gru.yaml``'s.
* any other name in ``VARIANTS``: the new loop with those fields changed (the experiment
  that chose the defaults).

Usage (from the repository root; one core)::

    python benchmarks/discriminator_schedule.py [--cells failing,passing] [--variants old,new]

Cells: ``failing`` (billiard translate_x@matched; pusher random rotate, c3, c8 at hold 5),
``hold2`` (pusher random c3, c6, c8 at hold 2), ``passing`` (billiard identity, c4, c3;
pusher random identity, c4), or cell names separated by commas. ``--fields`` trains on subsets
of the fed fields (``--fields "ball;ball,target;-ball_r"``): which fields hide a signal.
"""

from __future__ import annotations

import argparse
import copy
import math
import time
from dataclasses import replace

import torch
from torch import nn

from symsweep.data.labelled import TEST, TRAIN, VAL
from symsweep.stages.matching import matched_subset
from symsweep.sweep.cell import _labelled
from symsweep.sweep.grid import expand
from symsweep.sweep.systems import resolve_cell
from symsweep.util.seeding import derive_seed
from symsweep.verdicts.discriminator import (
    DiscriminatorConfig,
    GRUDiscriminator,
    History,
    Split,
    Standardiser,
    _loss_correct,
    train,
)
from symsweep.verdicts.inputs import feature_groups, gru_inputs, padded_features

BASE = ["data.rollout_workers=1", "discriminator.num_threads=1"]
BILLIARD = ["+experiment=quick", "env=billiard", "policy=random"]
PUSHER = ["+experiment=pusher", "env=pusher", "policy=random_pusher"]
CELLS = {
    "billiard/translate_x@matched": (BILLIARD + ["transform=translate_x"], True),
    "billiard/identity": (BILLIARD + ["transform=identity"], False),
    "billiard/c4": (BILLIARD + ["transform=c4"], False),
    "billiard/c3": (BILLIARD + ["transform=c3"], False),
    **{f"pusher/{t}": (PUSHER + [f"transform={t}"], False) for t in ("rotate", "c3", "c8", "identity", "c4")},
    **{f"pusher-hold2/{t}": (PUSHER + [f"transform={t}", "policy.agent.hold=2"], False) for t in ("c3", "c6", "c8")},
}
GROUPS = {
    "failing": ["billiard/translate_x@matched", "pusher/rotate", "pusher/c3", "pusher/c8"],
    "hold2": ["pusher-hold2/c3", "pusher-hold2/c6", "pusher-hold2/c8"],
    "passing": ["billiard/identity", "billiard/c4", "billiard/c3", "pusher/identity", "pusher/c4"],
}
#: Step-schedule variants tried while choosing the defaults (fields of DiscriminatorConfig).
VARIANTS: dict[str, dict] = {
    "new": {},
    # The step schedule as issue 12 measured it, before decisive stopping (issue 16): every
    # cell trains to its floor and patience (the "new" column of docs/benchmarks.md's schedule table).
    "plateau": {"decisive": False},
    "lr1e-3": {"lr": 1e-3},
    "lr1e-2": {"lr": 1e-2},
    "bs32": {"batch_size": 32},
    "wide": {"embed_dim": 32},
    "longer": {"min_steps": 1500, "max_steps": 4000, "patience": 600},
    "m1000": {"min_steps": 1000, "max_steps": 3000, "patience": 400},
    # Against memorising whole trajectories (pusher walls): random time crops, step differences.
    "crop10": {"crop": 0.1},
    "crop25": {"crop": 0.25},
    "crop50": {"crop": 0.5},
    "diffs": {"diffs": True},
    "crop25+diffs": {"crop": 0.25, "diffs": True},
    "crop50+diffs": {"crop": 0.5, "diffs": True},
    "crop75+diffs": {"crop": 0.75, "diffs": True},
    "static": {"drop_static": True},
    "crop50+diffs+static": {"crop": 0.5, "diffs": True, "drop_static": True},
    "crop50+diffs+long": {"crop": 0.5, "diffs": True, "min_steps": 1500, "max_steps": 4000, "patience": 600},
}


def old_train(train_split: Split, val_split: Split, seed: int, max_epochs: int = 60, patience: int = 12,
              lr: float = 3e-3, batch_size: int = 128) -> tuple[GRUDiscriminator, History]:
    """The epoch schedule symsweep had before: early-stopped on validation loss per epoch."""
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    model = GRUDiscriminator(train_split.x.shape[-1], 8, 32, 1)
    opt = torch.optim.Adam(model.parameters(), lr=lr, fused=True)
    loss_fn = nn.BCEWithLogitsLoss()
    hist = History()
    best_state, best_val, waited = copy.deepcopy(model.state_dict()), math.inf, 0
    n = len(train_split)
    for epoch in range(max_epochs):
        model.train()
        perm = torch.randperm(n, generator=gen)
        total = 0.0
        for i in range(0, n, batch_size):
            idx = perm[i : i + batch_size]
            opt.zero_grad(set_to_none=True)
            loss = loss_fn(model(train_split.x[idx], train_split.mask[idx]), train_split.y[idx])
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        val_loss, _ = _loss_correct(model, val_split)
        hist.train_loss.append(total / n)
        hist.steps.append((epoch + 1) * math.ceil(n / batch_size))
        if val_loss < best_val - 1e-4:
            best_val, waited, hist.best_step = val_loss, 0, hist.steps[-1]
            best_state = copy.deepcopy(model.state_dict())
        else:
            waited += 1
            if waited >= patience:
                break
    model.load_state_dict(best_state)
    return model, hist


def load(name: str, fields: str = ""):
    """The cell's splits for every input option, on the fed fields ``fields`` names (all when
    empty; ``-a,b`` is all but a and b)."""
    overrides, matched = CELLS[name]
    (cfg,) = expand(BASE + overrides)
    spec = resolve_cell(cfg)
    data, _ = _labelled(spec)
    if matched:
        data = matched_subset(data, spec.labels.schema, list(spec.init_support), spec.seed)
    x, lengths = padded_features(data.trajs, spec.labels.schema)
    x = x[..., field_features(spec.labels.schema, fields)]
    splits = {(s, d): make_splits(gru_inputs(x, lengths, s, d), lengths, data) for s in (False, True) for d in (False, True)}
    return splits, spec.test.discriminator, derive_seed(spec.seed, "train")


def field_features(schema, fields: str) -> list[int]:
    """The feature indices of the fed fields named in ``fields`` (see :func:`load`)."""
    groups = dict(feature_groups(schema))
    names = [f for f in fields.lstrip("-").split(",") if f]
    unknown = sorted(set(names) - set(groups))
    if unknown:
        raise SystemExit(f"--fields: {unknown} are not fed fields of this cell; choose from {sorted(groups)}")
    chosen = [f for f in groups if (f not in names) == fields.startswith("-")] if names else list(groups)
    return [i for f in chosen for i in groups[f]]


def make_splits(x, lengths, data) -> list[Split]:
    tr, va, te = (data.split == s for s in (TRAIN, VAL, TEST))
    norm = Standardiser(x[tr], lengths[tr])
    return [Split.from_numpy(norm(x[m]), lengths[m], data.label[m]) for m in (tr, va, te)]


def run(variant: str, splits, base: DiscriminatorConfig, seed: int) -> tuple[float, float, int, int]:
    cfg = base if variant == "old" else replace(base, **VARIANTS[variant])
    train_split, val_split, test_split = splits[cfg.drop_static, cfg.diffs]
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    if variant == "old":
        model, hist = old_train(train_split, val_split, seed)
    else:
        model, hist = train(train_split, val_split, cfg, seed)
    wall = time.perf_counter() - t0
    _, correct = _loss_correct(model, test_split)
    acc = correct / len(test_split)
    return acc, wall, hist.best_step, hist.steps[-1] if hist.steps else 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cells", default="failing,passing")
    p.add_argument("--variants", default="old,new")
    p.add_argument("--fields", default="", help="fed-field subsets to train on, separated by ';': each "
                   "a comma list of field names (ball,ball_vel) or all but some (-target); default all")
    args = p.parse_args(argv)
    names = [c for g in args.cells.split(",") for c in GROUPS.get(g, [g])]
    variants = args.variants.split(",")
    subsets = args.fields.split(";")
    print(f"{'cell':30s} {'fields':22s} {'n_train':>7s} {'n_test':>6s} "
          + " ".join(f"{v + ' acc':>12s} {'s':>5s} {'best/steps':>10s}" for v in variants), flush=True)
    for name in names:
        for fields in subsets:
            splits, base, seed = load(name, fields)
            cols = []
            for v in variants:
                acc, wall, best, steps = run(v, splits, base, seed)
                cols.append(f"{100 * acc:11.1f}% {wall:5.1f} {f'{best}/{steps}':>10s}")
            print(f"{name:30s} {fields or 'all':22s} {len(splits[False, False][0]):7d} {len(splits[False, False][2]):6d} "
                  + " ".join(cols), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
