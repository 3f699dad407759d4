"""Throughput of symsweep's discriminator training loop against a bare ``nn.GRU``.

What it measures
----------------
Two numbers, side by side in one run, on the same in-memory random tensors:

(a) **training loop** -- :func:`symsweep.verdicts.discriminator.train` itself, called with a
    :class:`~symsweep.verdicts.discriminator.DiscriminatorConfig` whose step budget is ``--epochs``
    epochs' worth of batches (``min_steps = max_steps``, one validation per epoch's worth of
    steps), ``batch_size=128`` and ``num_threads=--threads``, on :class:`~symsweep.verdicts.discriminator.Split` objects built with
    ``Split.from_numpy`` from random features and random 0/1 labels. A separate validation
    split of 10% the size is passed too, because ``train`` evaluates it (the untrained model
    once, then once per epoch's worth of steps). Only
    *training* sequence-steps are counted (``n * T * epochs``), but the whole call is
    timed, so model construction, state-dict copies, shuffling, gathering the batches,
    the embedding and head layers, the loss, Adam and validation are all charged to it.
    Random labels never decide a cell, so decisive stopping never cuts the run short.

(b) **bare GRU** -- a plain ``torch.nn.GRU(8, 32, batch_first=True)`` forward, ``sum()`` of
    its outputs and ``.backward()``, nothing else (no optimiser step), on inputs of shape
    ``(batch, T, 8)`` -- the embedded width the real GRU sees -- sliced from a preallocated
    tensor with the same batch size and the same number of batches per epoch, for the
    same number of epochs. Gradients are reset with ``zero_grad(set_to_none=True)`` each
    batch, as in the real loop, so neither side pays for gradient accumulation.

(c) **the paper's model, bare** -- :class:`~symsweep.verdicts.discriminator.GRUDiscriminator`'s
    forward, the BCE loss, ``.backward()`` and the same fused Adam step, on batches sliced in
    order from the same training split: the model with no loop around it (no shuffling, no
    gathering, no validation, no snapshots).

The ratio ``(a) / (b)`` says how much of the GRU's raw speed the real training loop keeps;
the target is >= 0.85 (the GRU should dominate, the loop around it should cost little).
``(c) / (b)`` and ``(a) / (c)`` split that into what the architecture costs beyond the GRU
(the embedding, the input gradient the embedding needs, the max-pool, the head, Adam) and
what the loop costs beyond the model.

``--device cuda`` (or ``auto`` on a GPU machine) runs both sides on the GPU: the splits and
the bare GRU's inputs are put there once, and each timed section ends with
``torch.cuda.synchronize()``, so queued kernels are charged to the side that queued them.

Why this shape
--------------
The machines this runs on are shared and noisy, so the two measurements are interleaved
(a, b, a, b, ...) for ``--repeats`` rounds after one untimed warm-up of each, and the
median of each is reported. Both use ``torch.set_num_threads(--threads)`` and
``time.perf_counter``. The script always exits 0: it reports, it does not gate.

Usage::

    python benchmarks/discriminator.py [--n 2500 --T 64 --features 4 --epochs 3 \\
        --repeats 3 --threads 1 --device cpu]

The last line printed is exactly ``ratio: 0.xx (target >= 0.85)``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

import numpy as np
import torch
from torch import nn

from symsweep.util.errors import ConfigError
from symsweep.verdicts.devices import resolve_device
from symsweep.verdicts.discriminator import DiscriminatorConfig, GRUDiscriminator, Split, train

BATCH_SIZE = 128
EMBED_DIM = 8
HIDDEN_DIM = 32
TARGET = 0.85


def make_split(rng: np.random.Generator, n: int, T: int, features: int, device: torch.device) -> Split:
    """Random features, full-length sequences (so the split keeps all T steps), random labels."""
    x = rng.standard_normal((n, T, features)).astype(np.float32)
    lengths = np.full(n, T, dtype=np.int64)
    y = rng.integers(0, 2, size=n)
    return Split.from_numpy(x, lengths, y, device)


def sync(device: torch.device) -> None:
    """Wait for the device's queued work, so it is charged to the section that queued it."""
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def time_training(
    train_split: Split, val_split: Split, epochs: int, threads: int, seed: int
) -> float:
    """Seconds for one whole ``symsweep.verdicts.discriminator.train`` call."""
    per_epoch = math.ceil(len(train_split) / BATCH_SIZE)
    cfg = DiscriminatorConfig(
        embed_dim=EMBED_DIM,
        hidden_dim=HIDDEN_DIM,
        batch_size=BATCH_SIZE,
        min_steps=epochs * per_epoch,  # runs the whole budget
        max_steps=epochs * per_epoch,
        eval_every=per_epoch,
        num_threads=threads,
    )
    sync(train_split.x.device)
    t0 = time.perf_counter()
    train(train_split, val_split, cfg, seed=seed)
    sync(train_split.x.device)
    return time.perf_counter() - t0


def time_bare_gru(gru: nn.GRU, inputs: torch.Tensor, epochs: int) -> float:
    """Seconds for ``epochs`` passes of forward + backward over ``inputs`` in training batches."""
    n = inputs.shape[0]
    gru.train()
    sync(inputs.device)
    t0 = time.perf_counter()
    for _ in range(epochs):
        for i in range(0, n, BATCH_SIZE):
            gru.zero_grad(set_to_none=True)
            out, _ = gru(inputs[i : i + BATCH_SIZE])
            out.sum().backward()
    sync(inputs.device)
    return time.perf_counter() - t0


def time_bare_model(train_split: Split, epochs: int, threads: int, seed: int) -> float:
    """Seconds for ``epochs`` passes of the paper's model (forward, loss, backward, Adam) over
    ``train_split`` in order: what :func:`time_training` costs less the loop around the model."""
    torch.manual_seed(seed)
    model = GRUDiscriminator(train_split.x.shape[-1], EMBED_DIM, HIDDEN_DIM).to(train_split.x.device)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3, fused=True)
    loss_fn = nn.BCEWithLogitsLoss()
    n = len(train_split)
    model.train()
    torch.set_num_threads(threads)
    sync(train_split.x.device)
    t0 = time.perf_counter()
    for _ in range(epochs):
        for i in range(0, n, BATCH_SIZE):
            opt.zero_grad(set_to_none=True)
            loss_fn(model(train_split.x[i : i + BATCH_SIZE]), train_split.y[i : i + BATCH_SIZE]).backward()
            opt.step()
    sync(train_split.x.device)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=2500, help="training sequences (default 2500)")
    p.add_argument("--T", type=int, default=64, help="sequence length (default 64)")
    p.add_argument("--features", type=int, default=4, help="input features (default 4)")
    p.add_argument("--epochs", type=int, default=3, help="epochs per measurement (default 3)")
    p.add_argument("--repeats", type=int, default=3, help="interleaved rounds (default 3)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", default="cpu", help="cpu | cuda | auto (default cpu)")
    args = p.parse_args(argv)
    try:
        device = resolve_device(args.device, field="--device")
    except ConfigError as e:
        p.error(str(e))
    if min(args.n, args.T, args.features, args.epochs, args.repeats, args.threads) < 1:
        p.error("all sizes must be >= 1")

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    n_val = max(1, args.n // 10)
    train_split = make_split(rng, args.n, args.T, args.features, device)
    val_split = make_split(rng, n_val, args.T, args.features, device)
    bare_inputs = torch.randn(args.n, args.T, EMBED_DIM).to(device)
    gru = nn.GRU(EMBED_DIM, HIDDEN_DIM, batch_first=True).to(device)

    steps = args.n * args.T * args.epochs  # training sequence-steps per measurement
    n_batches = math.ceil(args.n / BATCH_SIZE)
    print(
        f"n={args.n} (val {n_val}) T={args.T} features={args.features} epochs={args.epochs} "
        f"batch={BATCH_SIZE} ({n_batches} batches/epoch) threads={args.threads} "
        f"repeats={args.repeats} torch={torch.__version__} device={device}"
        + (f" ({torch.cuda.get_device_name(device)})" if device.type == "cuda" else "")
    )

    # Untimed warm-up of both paths (first-call allocator / kernel set-up).
    time_training(train_split, val_split, 1, args.threads, args.seed)
    torch.set_num_threads(args.threads)
    time_bare_gru(gru, bare_inputs, 1)
    time_bare_model(train_split, 1, args.threads, args.seed)

    loop_s: list[float] = []
    bare_s: list[float] = []
    model_s: list[float] = []
    for r in range(args.repeats):
        loop_s.append(
            time_training(train_split, val_split, args.epochs, args.threads, args.seed + r)
        )
        torch.set_num_threads(args.threads)
        bare_s.append(time_bare_gru(gru, bare_inputs, args.epochs))
        model_s.append(time_bare_model(train_split, args.epochs, args.threads, args.seed + r))
        print(
            f"round {r + 1}: train {steps / loop_s[-1]:>10,.0f} steps/s ({loop_s[-1]:.3f} s)   "
            f"bare GRU {steps / bare_s[-1]:>10,.0f} steps/s ({bare_s[-1]:.3f} s)   "
            f"bare model {steps / model_s[-1]:>10,.0f} steps/s ({model_s[-1]:.3f} s)"
        )

    loop_rate = steps / statistics.median(loop_s)
    bare_rate = steps / statistics.median(bare_s)
    model_rate = steps / statistics.median(model_s)
    ratio = loop_rate / bare_rate
    print(
        f"training loop (symsweep.verdicts.discriminator.train): {loop_rate:,.0f} sequence-steps/s (median)"
    )
    print(
        f"bare nn.GRU forward+backward:                 {bare_rate:,.0f} sequence-steps/s (median)"
    )
    print(
        f"the paper's model, no loop:                   {model_rate:,.0f} sequence-steps/s (median)"
    )
    print(
        f"model / bare GRU {model_rate / bare_rate:.3f} (what the architecture costs); "
        f"loop / model {loop_rate / model_rate:.3f} (what the loop costs)"
    )
    verdict = "meets" if ratio >= TARGET else "below"
    print(f"unrounded ratio {ratio:.4f}: {verdict} the target")
    print(f"ratio: {ratio:.2f} (target >= {TARGET})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
