"""Figures: a learning curve per cell, a heatmap per table. Headless (Agg) always."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from symsweep.verdicts.discriminator import History  # noqa: E402


def learning_curve(hist: History, title: str, path: Path) -> Path:
    fig, ax = plt.subplots(1, 2, figsize=(8, 3))
    steps = np.asarray(hist.steps) if len(hist.steps) == len(hist.train_loss) else np.arange(len(hist.train_loss))
    ax[0].plot(steps, hist.train_loss, label="train")
    ax[0].plot(steps, hist.val_loss, label="validation")
    if np.isfinite(hist.initial_loss):
        ax[0].axhline(hist.initial_loss, color="C1", ls=":", lw=0.8, label="validation, untrained")
    ax[0].set(xlabel="gradient step", ylabel="BCE loss")
    ax[0].legend()
    ax[1].plot(steps, hist.val_accuracy, color="C2", marker=".", clip_on=False)
    ax[1].axhline(0.5, color="grey", ls="--", lw=0.8)
    # Headroom above 1.0: a cell that separates perfectly must not vanish into the frame.
    ax[1].set(xlabel="gradient step", ylabel="validation accuracy", ylim=(0.4, 1.03))
    if hist.best_step >= 0:
        for a in ax:
            a.axvline(hist.best_step, color="grey", ls=":", lw=0.8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80, format="png")
    plt.close(fig)
    return path


def heatmap(tables: dict[str, tuple[list[str], list[str], np.ndarray, list[list[str]]]], path: Path) -> Path:
    """One panel per environment: rows transforms, columns policies, colour = accuracy."""
    n = max(1, len(tables))
    fig, axes = plt.subplots(1, n, figsize=(3.2 + 2.2 * n, 0.5 + 0.45 * max(len(r) for r, *_ in tables.values())), squeeze=False)
    for ax, (env, (rows, cols, acc, labels)) in zip(axes[0], tables.items(), strict=False):
        im = ax.imshow(acc, vmin=0.5, vmax=1.0, cmap="viridis", aspect="auto")
        ax.set_xticks(range(len(cols)), cols, rotation=30, ha="right")
        ax.set_yticks(range(len(rows)), rows)
        for i in range(len(rows)):
            for j in range(len(cols)):
                ax.text(j, i, labels[i][j], ha="center", va="center", fontsize=8,
                        color="white" if not np.isfinite(acc[i, j]) or acc[i, j] < 0.75 else "black")
        ax.set_title(env)
    fig.colorbar(im, ax=axes[0].tolist(), label="test accuracy")
    fig.savefig(path, dpi=100, bbox_inches="tight", format="png")
    plt.close(fig)
    return path


def scan_plot(curves: dict[str, list[tuple[float, float, float, float, str]]], margin: float, xlabel: str,
              title: str, path: Path) -> Path:
    """Accuracy against a scanned parameter, one curve per entry: points with their intervals
    (none where low = high), filled where the verdict is symmetric, and the band 0.5 +- margin
    shaded. An entry named ``... (trees)`` is drawn dashed, in the colour of the curve before it."""
    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.axhspan(0.5 - margin, 0.5 + margin, color="C2", alpha=0.15, lw=0, label=f"symmetric band (0.5 ± {margin:g})")
    ax.axhline(0.5, color="grey", ls="--", lw=0.8)
    k = -1
    for name, points in curves.items():
        x, acc, lo, hi, verdict = (np.array(v) for v in zip(*points, strict=True))
        second = name.endswith("(trees)")
        k += 0 if second else 1
        color = f"C{k % 10}"
        ax.errorbar(x, acc, yerr=[acc - lo, hi - acc], color=color, lw=1, capsize=0 if second else 2,
                    ls="--" if second else "-", alpha=0.6 if second else 1.0, label=name)
        sym = verdict == "symmetric"
        ax.scatter(x[sym], acc[sym], color=color, zorder=3, s=18)
        ax.scatter(x[~sym], acc[~sym], facecolors="white", edgecolors=color, zorder=3, s=18)
    ax.set(xlabel=xlabel, ylabel="test accuracy", ylim=(0.4, 1.03), title=title)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)
    return path


def training_curves(curves: dict[str, list[dict]], metrics: list[str], path: Path) -> Path:
    """One panel per task measure against environment steps, one line per policy (the running
    means a training logs every ``log_every`` steps, kept in the policy's record)."""
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.6 * len(metrics), 3), squeeze=False)
    for ax, metric in zip(axes[0], metrics, strict=True):
        for name, curve in curves.items():
            pts = [(p["steps"], p[metric]) for p in curve if p.get(metric) is not None]
            if pts:
                steps, values = zip(*pts, strict=True)
                ax.plot(np.asarray(steps) / 1e6, values, label=name)
        ax.set(xlabel="environment steps (M)", title=metric)
    axes[0][0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90, format="png")
    plt.close(fig)
    return path


def mirrored_paths_plot(paths: dict, path: Path) -> Path:
    """One panel per policy: paths from s0 (solid) and from g s0 mapped back by g (dashed),
    one colour per start, other point fields' starts (targets) as crosses."""
    fig, axes = plt.subplots(1, len(paths), figsize=(4.2 * len(paths), 4.2), squeeze=False)
    for ax, (name, mp) in zip(axes[0], paths.items(), strict=True):
        for i, (own, back) in enumerate(zip(mp.own, mp.mapped_back, strict=True)):
            ax.plot(own[:, 0], own[:, 1], color=f"C{i}", lw=1.2)
            ax.plot(back[:, 0], back[:, 1], color=f"C{i}", lw=1.2, ls="--")
            ax.plot(own[0, 0], own[0, 1], "o", color=f"C{i}", ms=4)
            for k in range(mp.points.shape[1]):
                ax.plot(mp.points[i, k, 0], mp.points[i, k, 1], "x", color=f"C{i}", ms=6)
        ax.set(title=f"{name}: solid from s0, dashed {mp.transform} from g s0, mapped back", aspect="equal",
               xlabel=mp.plane[0], ylabel=mp.plane[1])
        ax.title.set_fontsize(8)
    fig.tight_layout()
    fig.savefig(path, dpi=90, format="png")
    plt.close(fig)
    return path
