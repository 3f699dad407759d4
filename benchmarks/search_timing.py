"""How long the search takes on the UAV at the experiment's size, and what the sphere costs.

Runs the search alone (``search.certify=false``: the certificate's cells are sweep cells,
timed elsewhere) of ``+experiment=search_uav`` twice, side by side in one process, each from a
fresh directory (its own rollout included):

* **sphere**: the experiment's families, ``[axis, normal, line, mirror, rot]``: the search that
  is not told the axis;
* **circles**: ``[mirror, rot]`` about the frame's z, the search that is told it.

It prints each one's wall and CPU time, the ratio sphere / circles, and the sphere search's
wall time against the 10-minute budget (docs/search.md). Timings are of this machine at this
moment: the ratio is the figure to compare across machines.

Usage::

    python benchmarks/search_timing.py [hydra overrides, e.g. search.sphere_points=100]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src"), str(ROOT)]

from hydra import compose, initialize_config_dir  # noqa: E402

from symsweep.search.run import run_search  # noqa: E402
from symsweep.sweep.grid import config_dir  # noqa: E402

BUDGET_S = 600.0


def timed(families: str, overrides: list[str]) -> tuple[float, float, str]:
    """(wall, CPU) seconds of one search from a fresh directory, and what it found."""
    with tempfile.TemporaryDirectory() as tmp, initialize_config_dir(str(config_dir()), version_base="1.3"):
        cfg = compose("search", ["+experiment=search_uav", f"search.families={families}", "search.certify=false",
                                 f"paths.data={tmp}/data", f"paths.outputs={tmp}/outputs", *overrides])
        wall, cpu = time.perf_counter(), time.process_time()
        outcome = run_search(cfg)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return wall, cpu, ", ".join(outcome.transforms)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    sphere = timed("[axis,normal,line,mirror,rot]", args.overrides)
    circles = timed("[mirror,rot]", args.overrides)
    for name, (wall, cpu, found) in (("sphere", sphere), ("circles", circles)):
        print(f"{name:8s} {wall:7.1f} s wall {cpu:7.1f} s CPU; proposes {found}")
    print(f"sphere / circles: {sphere[0] / circles[0]:.2f} (wall), {sphere[1] / circles[1]:.2f} (CPU); "
          f"sphere search {sphere[0] / BUDGET_S:.2f} of the {BUDGET_S / 60:.0f}-minute budget")


if __name__ == "__main__":
    main()
