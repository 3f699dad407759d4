"""Paths from mirrored starts (symsweep.sweep.mirrored): exact for an equivariant closed loop, and the
picture written by evaluate."""

from __future__ import annotations

import numpy as np
import pytest

from symsweep.sweep.mirrored import mirrored_paths
from symsweep.util.errors import SchemaError
from tests.helpers.config import compose_config


@pytest.mark.parametrize("transform", ["reflect_x", "reflect_y", "c2"])
def test_a_deterministic_equivariant_closed_loop_maps_back_onto_its_own_path(transform):
    # No force at all: the billiard is deterministic and D4-equivariant, walls included, so
    # the path from g s0, mapped back by g, is the path from s0.
    cfg = compose_config("env=billiard", "policy=random", "policy.agent.std=0.0")
    mp = mirrored_paths(cfg, transform, 4)
    assert len(mp.own) == len(mp.mapped_back) == 4 and mp.plane == ["x0", "y0"]
    for own, back in zip(mp.own, mp.mapped_back, strict=True):
        assert own.shape == back.shape == (64, 2)
        np.testing.assert_allclose(back, own, atol=1e-5)


def test_a_random_policy_does_not_map_back_onto_its_own_path():
    # The same with kicks: each run draws its own, so the picture shows a spread, not a bug.
    cfg = compose_config("env=billiard", "policy=random")
    mp = mirrored_paths(cfg, "reflect_x", 3)
    assert max(float(np.abs(b - o).max()) for o, b in zip(mp.own, mp.mapped_back, strict=True)) > 0.1


@pytest.mark.parametrize("transform", ["c4", "rotate", "translate_x"])
def test_only_a_fixed_involution_can_be_mapped_back(transform):
    cfg = compose_config("env=billiard", "policy=random")
    with pytest.raises(SchemaError, match="fixed mirror or half turn"):
        mirrored_paths(cfg, transform, 2)


def test_the_uav_targets_are_drawn_beside_the_paths():
    cfg = compose_config("env=uav_wind", "policy=random_uav")
    mp = mirrored_paths(cfg, "reflect_x", 2)
    assert mp.plane == ["x", "y"] and mp.points.shape == (2, 2, 2)
    assert all(len(o) > 1 and len(b) > 1 for o, b in zip(mp.own, mp.mapped_back, strict=True))
