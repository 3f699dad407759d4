"""symsweep's Hydra sweeper: Hydra's basic sweep, then the closure cells (``report.closure``).

Hydra only instantiates sweepers that live in the ``hydra_plugins`` namespace, so the class
sits here; its logic is in :mod:`symsweep.sweep.closure`."""
