"""symsweep's grid expansion is Hydra's basic sweeper's, checked against the sweeper itself.

``symsweep.sweep.grid`` re-states the expansion on Hydra's public override parser so that the
package never imports ``hydra._internal``. This test does import it, on purpose: if a Hydra
release changes how the basic sweeper expands a grid, it fails here, loudly, instead of the
callback validating a different grid from the one the launcher runs.
"""

from __future__ import annotations

import pytest
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException

from symsweep.sweep.grid import job_overrides

GRIDS = [
    ({}, ["transform=c4"]),
    ({"transform": "identity,c2,c4"}, []),
    ({"transform": "identity,c2", "seed": "0,1,2"}, ["env=billiard"]),
    ({"transform": "identity,c2"}, ["transform=c8"]),  # the command line replaces a configured sweep
    ({"policy": "random,rl"}, ["transform=identity,c3", "data.n_traj=100"]),
    ({}, ["transform=rotate_by", "transform.angle=range(0,181,45)"]),
    ({}, ["+extra=a,b", "~control", "seed=choice(3,4)"]),
    ({}, ["seed=range(3)"]),
]


@pytest.mark.parametrize("params,cli", GRIDS)
def test_the_grid_is_the_basic_sweepers(params, cli):
    args = [f"{k}={v}" for k, v in params.items()] + cli
    want = BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(args), None)[0]
    assert job_overrides(params, cli) == want


def test_an_interval_sweep_is_refused_as_the_basic_sweeper_refuses_it():
    with pytest.raises(HydraException, match="interval"):
        job_overrides({}, ["discriminator.lr=interval(0.001,0.01)"])
    with pytest.raises(HydraException):
        BasicSweeper.split_arguments(
            OverridesParser.create().parse_overrides(["discriminator.lr=interval(0.001,0.01)"]), None
        )
