"""``python -m symsweep.export``: a sweep's group as group.yaml, and the canonical rule built on it."""

from __future__ import annotations

import pytest
import yaml

from symsweep.canonical.groupfile import load
from symsweep.canonical.rule import Canonicaliser
from symsweep.export import group_file
from symsweep.groups.summary import summarise_group
from symsweep.schema.fields import Frame
from symsweep.sweep.grid import config_dir
from symsweep.util.errors import ConfigError
from symsweep.verdicts.rule import ASYMMETRIC as A
from symsweep.verdicts.rule import SYMMETRIC as S

PLANE = Frame(dim=2, axes=("x", "y"))
SPACE = Frame(dim=3, axes=("x", "y", "z"))


def schema(env: str) -> dict:
    return yaml.safe_load((config_dir() / "env" / f"{env}.yaml").read_text())["schema"]


@pytest.mark.parametrize(("env", "frame", "cells", "name", "gens"), [
    ("billiard", PLANE, [("identity", S, .5), ("c4", S, .5), ("c8", A, .7), ("reflect_x", S, .5),
                         ("translate_x", A, .9)], "D4", ("c4", "reflect_x")),
    ("uav_wind", SPACE, [("identity", S, .5), ("rotate_z", S, .5), ("reflect_x", S, .5), ("rotate_x", A, 1.0),
                         ("translate_z", A, .9)], "O(2)", ("rotate_z", "reflect_x")),
    ("pusher", PLANE, [("c2", S, .5), ("c4@matched", S, .5), ("c3", A, .8), ("reflect_y", S, .5)],
     "D4", ("c4", "reflect_y")),
])
def test_the_summary_becomes_a_group_file_the_rule_reads(tmp_path, env, frame, cells, name, gens):
    s = summarise_group(env, "random", "observational", frame, cells)
    gf = group_file(s, schema(env), {"env": env})
    assert (gf.name, gf.generators) == (name, gens)  # the matched variant names its element
    assert gf.evidence["broken"] == {c: 100 * a for c, v, a in cells if v == A}
    from symsweep.canonical.groupfile import dump

    back = load(dump(gf, tmp_path / "group.yaml"))
    assert back.group == s.exact
    columns = [c for f in back.schema.fields if f.feed for c in f.columns]
    Canonicaliser(back, columns)  # a rule can be built on what was written


def test_a_trivial_group_is_refused():
    s = summarise_group("billiard", "rl", "observational", PLANE, [("c4", A, .9), ("reflect_x", A, .9)])
    with pytest.raises(ConfigError, match="no element about the rotation axis reads symmetric"):
        group_file(s, schema("billiard"), {})
