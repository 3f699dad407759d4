"""DVC stage: discriminate. Runs the experiment's Hydra multirun (one GRU per cell).

    python pipeline/discriminate.py +experiment=quick [hydra overrides...]

This is exactly `python -m symsweep <overrides> -m`, so DVC and the CLI share one path.
"""

import sys

from symsweep.__main__ import main

if __name__ == "__main__":
    sys.argv = [sys.argv[0], *sys.argv[1:], "--multirun"]
    main()
