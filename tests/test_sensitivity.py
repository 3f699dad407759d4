"""The planted-violation control's cache (``data/sensitivity/``), through the real stages."""

from __future__ import annotations

import json

from symsweep.stages.rollout import ensure_trajectories
from symsweep.stages.sensitivity import ensure_sensitivity
from symsweep.sweep.systems import resolve_cell
from tests.helpers.config import compose_config

SMALL = ["data.n_traj=300", "env.sim.horizon=16", "data.rollout_workers=1", "control.initial_state=false",
         "discriminator.min_steps=40", "discriminator.max_steps=80", "sensitivity.rarities=[0.2]"]


def test_a_damaged_cached_planted_control_is_rebuilt_not_trusted(tmp_path):
    """A control file that is not one (truncated, or an older format) is made again, with the
    same result, rather than failing every cell of the source with a JSON error."""
    spec = resolve_cell(compose_config("transform=c4", f"paths.data={tmp_path}", *SMALL))
    rollout = ensure_trajectories(spec.source)
    first = ensure_sensitivity(spec.sensitivity, spec.test, rollout, spec.source.key)
    assert first is not None and set(first.tried) == {0.2}
    (path,) = spec.sensitivity.directory.glob("*.json")
    for damage in ('{"feature": "ball_x", "tri', '{"feature": "ball_x"}', '[]', '{"feature": 1, "tried": 3}'):
        path.write_text(damage)
        assert ensure_sensitivity(spec.sensitivity, spec.test, rollout, spec.source.key) == first, damage
    assert json.loads(path.read_text())["feature"] == first.feature
