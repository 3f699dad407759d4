"""What the search writes: ``search.md`` and ``search.csv`` (its minima and proposals), the
profile of the objective over each family (``search_profile.csv``), and ``search.png``, the
objective drawn around each circle, so that a reader sees where the minima lie and how they
stand against the null's quantile. The certificate's own tables follow from the report."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np
from rich.console import Console

from symsweep.data.store import atomic_path
from symsweep.groups.algebra import MIRROR, ROTATION
from symsweep.groups.algebra import element as place
from symsweep.schema.fields import Frame
from symsweep.search.optimise import FamilyResult
from symsweep.search.sphere import SphereResult, circle_points
from symsweep.tracking import tables
from symsweep.tracking.plots import plt

HEADER = ("family", "minimum", "objective", "p_value", "kept", "starts")


def minima_rows(results: list[FamilyResult | SphereResult]) -> list[tuple]:
    """One row per refined minimum: a circle's by its angle (degrees), a sphere's by its
    direction's name (``z``, ``tilt0.31az122.5``), sorted along the family."""
    rows = []
    for r in results:
        if isinstance(r, SphereResult):
            found = sorted(((r.family.direction_name(np.asarray(m.u)), m) for m in r.minima), key=lambda x: x[0])
        else:
            found = [(f"{m.deg:.2f}", m) for m in sorted(r.minima, key=lambda m: m.deg)]
        name = r.family.name + (r.family.suffix if isinstance(r, FamilyResult) else "")
        rows += [(name, where, f"{m.value:.3g}", f"{m.p_value:.3g}", "yes" if m.p_value >= r.alpha else "no",
                  "+".join(m.starts)) for where, m in found]
    return rows


def found_words(r: FamilyResult | SphereResult) -> str:
    if r.whole:
        return r.lattice or ("the whole sphere" if isinstance(r, SphereResult) else "the whole circle")
    return r.lattice or "nothing"


#: The sweep's named turns (schema.transforms); with each frame axis's ``reflect_<axis>``, a
#: proposal that is one of them is shown with its sweep name too, so that a search's
#: ``mirror0`` reads as the sweep's ``reflect_y``.
SWEEP_TURNS = ("c2", "c3", "c4", "c6", "c8")


def sweep_names(frame: Frame, about: str | None = None) -> dict[tuple[str, Fraction], str]:
    """The group element each named sweep transform (:data:`SWEEP_TURNS`, the frame's
    reflections) is in ``frame`` (about ``about``), by its place: (kind, turn) -> the sweep's
    name. Names that are no element of the group about that axis are left out."""
    out: dict[tuple[str, Fraction], str] = {}
    for name in [*SWEEP_TURNS, *(f"reflect_{a}" for a in frame.axes)]:
        e = place(name, frame, about=about)
        if e.kind in (MIRROR, ROTATION):
            out.setdefault((e.kind, e.turn), name)
    return out


def named(spec: str, frame: Frame | None, about: str | None = None) -> str:
    """``spec``, with the sweep's name for the same element beside it where it has one:
    ``mirror0 (reflect_y)``, ``rot90 (c4)``."""
    if frame is None:
        return spec
    e = place(spec, frame, about=about)
    alias = sweep_names(frame, about).get((e.kind, e.turn)) if e.kind in (MIRROR, ROTATION) else None
    return f"{spec} ({alias})" if alias and alias != spec else spec


def write_search(results: list[FamilyResult], identity: tuple[float, float], transforms: list[str],
                 out: Path, console: Console | None = None, unit: str = "MMD²", frame: Frame | None = None,
                 about: str | None = None) -> list[Path]:
    """Write the search's tables and plot under ``out``; print the minima table. ``unit`` names
    the objective's values (search.objective: MMD², or the trees' held-out AUC less ½); with
    ``frame`` (and the axis the circles turned ``about``), each proposal that a sweep names
    otherwise is shown with that name too."""
    rows = minima_rows(results)
    stat, threshold = identity
    md = ["# Search", "",
          f"Objective: {unit}. The identity's {stat:.3g}; the null's quantile (the acceptance line) {threshold:.3g}.",
          "",
          tables.markdown(HEADER, rows), ""]
    said = []
    for r in results:
        said.append(f"- {r.family.name}: {found_words(r)}; proposed: "
                    f"{', '.join(named(p, frame, about) for p in r.proposals) or 'none'}")
        if getattr(r, "unrefined", None):
            said.append(f"  ({len(r.unrefined)} more grid minima, far above the acceptance line, not refined: "
                        "search.refine_within)")
    said.append(f"Certified as cells (Holm over all of them): {', '.join(transforms)}")
    md += [*said[:-1], "", said[-1], ""]
    profile = []
    for r in results:
        if isinstance(r, SphereResult):
            profile += [(r.family.name, *(f"{a:.3f}" for a in r.family.angles(u)), f"{v:.6g}")
                        for u, v in zip(r.points, r.values, strict=True)]
        else:
            profile += [(r.family.name + r.family.suffix, f"{d:g}", "", f"{v:.6g}")
                        for d, v in zip(r.grid, r.values, strict=True)]
    tables.write_files(out, {"search.md": "\n".join(md), "search.csv": tables.csv_text(HEADER, rows),
                             "search_profile.csv": tables.csv_text(("family", "deg_or_polar", "azimuth", "objective"),
                                                                   profile)})
    with atomic_path(out / "search.png") as tmp:
        objective_plot(results, threshold, tmp, unit)
    console = console or Console()
    console.print(tables.rich("search: refined minima of the objective", HEADER, rows, right=HEADER[1:4]))
    for line in said:
        console.print(line)
    return [out / n for n in ("search.md", "search.csv", "search_profile.csv", "search.png")]


def objective_plot(results: list[FamilyResult | SphereResult], threshold: float, path: Path,
                   unit: str = "MMD²") -> Path:
    """One polar panel per family. A circle: the objective at each angle (a mirror line at phi
    drawn at phi and phi + 180, the same line), the null's quantile as a dashed circle, kept
    minima as dots; the radius is the square root of the objective (MMD for MMD²), so that the
    minima stand apart from the centre. A sphere family: the hemisphere seen from above its pole (the
    frame's rotation axis at the centre, the equator at the rim: radius is the polar angle),
    each profile direction coloured by the objective's log10, those below the null's quantile ringed,
    kept minima as red dots, an accepted circle of minima drawn through."""
    fig, axes = plt.subplots(1, len(results), figsize=(4.2 * len(results), 4.4),
                             subplot_kw={"projection": "polar"}, squeeze=False)
    for ax, r in zip(axes[0], results, strict=True):
        if isinstance(r, SphereResult):
            _sphere_panel(ax, r, threshold)
            continue
        reps = int(round(360.0 / r.family.period))
        deg = np.concatenate([r.grid + k * r.family.period for k in range(reps)] + [r.grid[:1] + 360.0])
        val = np.concatenate([r.values] * reps + [r.values[:1]])
        ax.plot(np.deg2rad(deg), np.sqrt(np.maximum(val, 0.0)), lw=1.2, color="C0", label=f"sqrt({unit}) (search data)")
        ring = np.linspace(0, 2 * np.pi, 361)
        ax.plot(ring, np.full_like(ring, np.sqrt(max(threshold, 0.0))), "--", color="grey", lw=0.8,
                label="null quantile")
        for m in r.kept:
            for k in range(reps):
                ax.plot(np.deg2rad(m.deg + k * r.family.period), np.sqrt(max(m.value, 0.0)), "o", color="C3", ms=4)
        ax.set_title(f"{r.family.name}: " + ("whole circle" if r.whole else (r.lattice or "no minimum kept")),
                     fontsize=9)
        ax.tick_params(labelsize=7)
    circles = [ax for ax, r in zip(axes[0], results, strict=True) if not isinstance(r, SphereResult)]
    if circles:  # a sphere panel has no line to name
        circles[0].legend(fontsize=7, loc="lower left", bbox_to_anchor=(-0.1, -0.15))
    fig.tight_layout()
    fig.savefig(path, dpi=90, format="png")
    plt.close(fig)
    return path


def _sphere_panel(ax, r: SphereResult, threshold: float) -> None:
    polar, azimuth = np.array([r.family.angles(u) for u in r.points]).T
    # the trees' AUC less 1/2 can read below 0 at a symmetry: floored a decade under the line
    shade = np.log10(np.maximum(r.values, max(threshold, 1e-11) / 10.0))
    ax.scatter(np.deg2rad(azimuth), polar, c=shade, s=14, cmap="viridis_r")
    below = r.values <= threshold
    ax.scatter(np.deg2rad(azimuth[below]), polar[below], s=40, facecolors="none", edgecolors="k", lw=0.6)
    for m in r.kept:
        p, a = r.family.angles(np.asarray(m.u))
        ax.plot(np.deg2rad(a), p, "o", color="C3", ms=5)
    if r.circle is not None:
        ring = np.array([r.family.angles(u) for u in circle_points(np.asarray(r.circle), 2.0)])
        ax.plot(np.deg2rad(ring[:, 1]), ring[:, 0], ".", color="C3", ms=1.5)
    ax.set_ylim(0, 90)
    ax.set_title(f"{r.family.name}: {found_words(r)}"[:70], fontsize=8)
    ax.tick_params(labelsize=7)


RESOLUTION_HEADER = ("element", "verdict", "tilt_deg", "tilted", "tilted_verdict", "smallest_rejected_deg")


def resolution_rows(pairs: list[tuple[str, float, str]], rows) -> list[tuple]:
    """Each certified-or-not proposal beside its tilted cells' verdicts (each transform's best
    answer, ``@intervened`` where the observational cell was confounded), and the smallest tilt
    the certificate rejects ("asymmetric"): what the certificate tells apart from the element."""
    verdict = {r.transform.partition("@")[0]: r.verdict for r in rows if r.best_answer}
    out = []
    for element in dict.fromkeys(p for p, _, _ in pairs):
        mine = sorted((t, spec) for p, t, spec in pairs if p == element)
        rejected = [t for t, spec in mine if verdict.get(spec) == "asymmetric"]
        smallest = f"{min(rejected, key=abs):g}" if rejected else f"none up to {max(abs(t) for t, _ in mine):g}"
        out += [(element, verdict.get(element, "?"), f"{t:g}", spec, verdict.get(spec, "?"), smallest) for t, spec in mine]
    return out


def write_resolution(pairs: list[tuple[str, float, str]], rows, out: Path, console: Console | None = None) -> Path:
    """``resolution.{md,csv}``: :func:`resolution_rows` as tables, and printed."""
    body = resolution_rows(pairs, rows)
    md = ["# Resolution", "", "Each proposed element beside the cells of it tilted by each angle (search.tilts), "
          "decided in the same Holm family; the last column is the smallest tilt that reads asymmetric.", "",
          tables.markdown(RESOLUTION_HEADER, body), ""]
    tables.write_files(out, {"resolution.md": "\n".join(md), "resolution.csv": tables.csv_text(RESOLUTION_HEADER, body)})
    (console or Console()).print(tables.rich("search: what the certificate tells apart", RESOLUTION_HEADER, body))
    return out / "resolution.md"
