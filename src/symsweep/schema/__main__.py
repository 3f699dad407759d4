"""``python -m symsweep.schema <env-id>`` or ``--minari <dataset-id>``: the spaces and a schema skeleton to fill in."""

import sys

from symsweep.schema.help import main
from symsweep.util.cli import run

run(main, sys.argv[1:])
