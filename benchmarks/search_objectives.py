"""The search's two objectives side by side: what each reads, and what each costs per candidate.

For one experiment's search trajectories (rolled out if missing, as the search does), both
objectives are built on the same halves and evaluated on the same candidates, interleaved, so
the machine's noise falls on both alike. Per candidate it prints each objective's value in units
of its own acceptance line (below 1: it reads as the identity does) and its permutation or rank
p-value, then each objective's median seconds per evaluation and their ratio.

    python benchmarks/search_objectives.py                                  # the pusher
    python benchmarks/search_objectives.py --experiment search_uav mirror0_z rot10_z rotate_tilt10az0

The pusher's pen is D4 (mirror0, mirror45, rot90 are symmetries; mirror10, rot10 are not), and
docs/search.md#objective reads the table.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src"), str(ROOT)]

from hydra import compose, initialize_config_dir  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

from symsweep.search.run import OBJECTIVES, make_objective, search_data  # noqa: E402
from symsweep.sweep.grid import config_dir  # noqa: E402
from symsweep.util.seeding import derive_seed  # noqa: E402

PUSHER = ["mirror0", "mirror45", "rot90", "mirror1", "mirror2", "mirror10", "rot2", "rot10", "mirror22.5"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--experiment", default="search_pusher")
    parser.add_argument("candidates", nargs="*", help=f"transform specs (default, the pusher's: {' '.join(PUSHER)})")
    parser.add_argument("--override", action="append", default=[], help="a Hydra override, e.g. paths.data=...")
    args = parser.parse_args()
    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        cfg = compose("search", [f"+experiment={args.experiment}", *args.override])
    trajs, schema = search_data(cfg)
    s, seed = cfg.search, derive_seed(int(cfg.seed), "search", "objective")
    built = {name: make_objective(OmegaConf.merge(s, {"objective": name}), trajs, schema, seed) for name in OBJECTIVES}
    lines = {name: o.reference(float(s.alpha), int(s.n_perm))[1] for name, o in built.items()}
    print(f"{args.experiment}: {trajs.n_traj} search trajectories; acceptance lines "
          + ", ".join(f"{n} {v:.3g}" for n, v in lines.items()))
    print(f"{'candidate':<18} {'mmd/line':>9} {'mmd p':>7} {'trees/line':>11} {'trees p':>9}")
    seconds: dict[str, list[float]] = {n: [] for n in built}
    for spec in args.candidates or PUSHER:
        read = {}
        for name, o in built.items():
            start = time.perf_counter()
            value = o(spec)
            seconds[name].append(time.perf_counter() - start)
            read[name] = (value / lines[name], o.p_value(spec, int(s.n_perm)))
        print(f"{spec:<18} {read['mmd'][0]:>9.2f} {read['mmd'][1]:>7.3f} {read['trees'][0]:>11.2f} {read['trees'][1]:>9.2g}")
    per = {n: statistics.median(v) for n, v in seconds.items()}
    print("seconds per evaluation (median): " + ", ".join(f"{n} {v:.3f}" for n, v in per.items())
          + f"; ratio trees/mmd {per['trees'] / per['mmd']:.1f}")


if __name__ == "__main__":
    main()
