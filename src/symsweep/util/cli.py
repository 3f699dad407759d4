"""Shared exit behaviour for the command-line entry points.

A :class:`SymsweepError` is the user's to fix, so it is printed as one clear line and the
process exits with status 2; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable, Sequence

from symsweep.util.errors import SymsweepError


def run(main: Callable[[list[str]], int], argv: Sequence[str]) -> None:
    logging.basicConfig(level=logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] - %(message)s")
    try:
        code = main(list(argv))
    except SymsweepError as e:
        print(f"error: {e}", file=sys.stderr)
        code = 2
    raise SystemExit(code)
