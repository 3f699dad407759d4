"""parse_schema validation errors and the to_dict round trip."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from symsweep.schema.parse import parse_schema
from symsweep.util.errors import SchemaError


def base_2d():
    return {
        "frame": {"dim": "2d", "axes": ["x", "y"], "bounds": {"x": [-1, 1], "y": [-1, 1]}, "anchor": "pos"},
        "fields": {
            "pos": {"kind": "point", "columns": ["x0", "y0"]},
            "vel": {"kind": "vector", "columns": ["vx0", "vy0"]},
            "force": {"kind": "vector", "columns": ["fx0", "fy0"], "feed": False},
            "theta": {"kind": "angle", "columns": ["th"]},
            "head": {"kind": "angle", "columns": ["hc", "hs"]},
            "rel": {"kind": "relative_angle", "columns": ["rc", "rs"], "encoding": "cossin"},
            "omega": {"kind": "angular_rate", "columns": "w"},
            "m": {"kind": "scalar", "columns": ["mass"]},
        },
    }


def base_3d():
    return {
        "frame": {"dim": 3, "axes": ["x", "y", "z"], "bounds": {"z": [0.0, 2.5]}, "anchor": "pos", "rotation_axis": "y"},
        "fields": {
            "pos": {"kind": "point", "columns": ["x", "y", "z"]},
            "vel": {"kind": "vector", "columns": ["vx", "vy", "vz"]},
            "spin": {"kind": "axial", "columns": ["wx", "wy", "wz"]},
            "yaw": {"kind": "angle", "columns": ["yaw"], "about": "z"},
            "roll": {"kind": "angle", "columns": ["rc", "rs"], "about": "x"},
            "rate": {"kind": "angular_rate", "columns": ["r"], "about": "z"},
        },
    }


def with_field(spec, name, field):
    spec = copy.deepcopy(spec)
    spec["fields"][name] = field
    return spec


@pytest.mark.parametrize(
    "spec,needles",
    [
        (with_field(base_2d(), "wheel", {"kind": "spinor", "columns": ["s"]}), ["wheel", "spinor", "kind"]),
        (with_field(base_2d(), "goal", {"kind": "point", "columns": ["gx", "gy", "gz"]}), ["goal", "2 columns", "got 3"]),
        (with_field(base_3d(), "goal", {"kind": "point", "columns": ["gx", "gy"]}), ["goal", "3 columns", "got 2"]),
        (with_field(base_2d(), "acc", {"kind": "vector", "columns": ["ax"]}), ["acc", "got 1"]),
        (with_field(base_2d(), "spin", {"kind": "axial", "columns": ["a", "b", "c"]}), ["spin", "axial", "3d"]),
        (with_field(base_3d(), "spin2", {"kind": "axial", "columns": ["a", "b"]}), ["spin2", "3 columns"]),
        (with_field(base_2d(), "vel2", {"kind": "vector", "columns": ["vx1", "vy0"]}), ["vel2", "'vy0'", "'vel'"]),
        (with_field(base_2d(), "dup", {"kind": "scalar", "columns": ["x0"]}), ["dup", "'x0'", "'pos'"]),
        (with_field(base_2d(), "rate2", {"kind": "angular_rate", "columns": ["a", "b"]}), ["rate2", "angular_rate"]),
        (with_field(base_2d(), "ang", {"kind": "angle", "columns": ["a", "b", "c"]}), ["ang"]),
        (with_field(base_2d(), "ang", {"kind": "angle", "columns": ["a"], "encoding": "polar"}), ["ang", "encoding"]),
        (with_field(base_2d(), "ang", {"kind": "angle", "columns": ["a"], "about": "z"}), ["ang", "about"]),
        (with_field(base_3d(), "ang", {"kind": "angle", "columns": ["a"], "about": "w"}), ["'w'"]),
        (with_field(base_2d(), "nocols", {"kind": "scalar", "columns": []}), ["nocols", "columns"]),
        (with_field(base_2d(), "notmap", 5), ["notmap"]),
    ],
)
def test_field_errors_name_the_field(spec, needles):
    with pytest.raises(SchemaError) as ei:
        parse_schema(spec)
    msg = str(ei.value)
    for n in needles:
        assert n in msg, (n, msg)


def test_anchor_must_be_a_point_field():
    spec = base_2d()
    spec["frame"]["anchor"] = "vel"
    with pytest.raises(SchemaError, match="anchor 'vel' must name a point field"):
        parse_schema(spec)
    spec["frame"]["anchor"] = "nonexistent"
    with pytest.raises(SchemaError, match="'nonexistent'"):
        parse_schema(spec)


@pytest.mark.parametrize("dim", [0, 4, "4d", "xyz", None, "2"])
def test_bad_frame_dim(dim):
    spec = base_2d()
    spec["frame"]["dim"] = dim
    with pytest.raises(SchemaError, match=r"schema\.frame\.dim") as ei:
        parse_schema(spec)
    assert repr(dim) in str(ei.value)


@pytest.mark.parametrize(
    "frame_patch,needle",
    [
        ({"axes": ["x", "x"]}, "axes"),
        ({"axes": ["x", "y", "z"]}, "axes"),
        ({"bounds": {"q": [0, 1]}}, "'q'"),
        ({"bounds": {"x": [1, -1]}}, "bounds.x"),
        ({"bounds": {"x": [0]}}, "bounds.x"),
    ],
)
def test_bad_frame(frame_patch, needle):
    spec = base_2d()
    spec["frame"].update(frame_patch)
    with pytest.raises(SchemaError, match=needle):
        parse_schema(spec)


def test_bad_rotation_axis_3d():
    spec = base_3d()
    spec["frame"]["rotation_axis"] = "w"
    with pytest.raises(SchemaError, match="rotation_axis"):
        parse_schema(spec)


def test_where_prefix_is_used():
    spec = with_field(base_2d(), "wheel", {"kind": "spinor", "columns": ["s"]})
    with pytest.raises(SchemaError, match=r"env foo: schema\.fields\.wheel"):
        parse_schema(spec, where="env foo: schema")
    with pytest.raises(SchemaError, match="frame"):
        parse_schema({"fields": {}})
    with pytest.raises(SchemaError, match="fields"):
        parse_schema({"frame": {"dim": 2}, "fields": {}})


@pytest.mark.parametrize("make", [base_2d, base_3d])
def test_to_dict_round_trips(make):
    s = parse_schema(make())
    d = s.to_dict()
    again = parse_schema(d)
    assert again == s
    # and through JSON, as stored in Parquet metadata
    assert parse_schema(json.loads(json.dumps(d))) == s
    assert again.to_dict() == d


def test_parsed_values():
    s = parse_schema(base_2d())
    assert s.frame.dim == 2 and s.frame.axes == ("x", "y") and s.frame.anchor == "pos"
    assert s.frame.bounds == {"x": (-1.0, 1.0), "y": (-1.0, 1.0)}
    assert s.field("head").encoding == "cossin"
    assert s.field("theta").encoding == "scalar"
    assert s.field("omega").columns == ("w",)
    assert s.field("force").feed is False
    assert "fx0" in s.columns and "fx0" not in s.fed_columns
    with pytest.raises(SchemaError, match="'nope'"):
        s.field("nope")
    s3 = parse_schema(base_3d())
    assert s3.frame.rotation_axis == "y"
    assert s3.field("yaw").about == "z"


def test_omegaconf_input_accepted():
    cfg = OmegaConf.load(Path(__file__).resolve().parents[1] / "conf" / "env" / "billiard.yaml")
    s = parse_schema(cfg.schema)
    assert s.frame.anchor == "pos"
    assert s.fed_columns == ["x0", "y0", "vx0", "vy0"]
    assert parse_schema(s.to_dict()) == s


def test_1d_frame_reflects_and_translates_but_never_rotates():
    import numpy as np

    from symsweep.schema.transforms import parse_transform
    from symsweep.util.errors import TransformError

    spec = {
        "frame": {"dim": "1d", "axes": ["x"], "bounds": {"x": [-1.0, 1.0]}, "anchor": "pos", "origin": {"x": 0.25}},
        "fields": {"pos": {"kind": "point", "columns": ["p"]}, "vel": {"kind": "vector", "columns": ["v"]}},
    }
    schema = parse_schema(spec)
    assert schema.frame.dim == 1
    R, b = parse_transform("reflect_x", schema).sample(3, np.random.default_rng(0), np.zeros((3, 1)))
    out = schema.apply({"p": np.array([0.0, 0.25, 1.0]), "v": np.array([1.0, -2.0, 0.5])}, R, b, np.arange(3))
    # Mirrored through the frame's origin x = 0.25, not through 0.
    np.testing.assert_allclose(out["p"], [0.5, 0.25, -0.5])
    np.testing.assert_allclose(out["v"], [-1.0, 2.0, -0.5])
    for bad in ("c2", "rotate"):
        with pytest.raises(TransformError, match="1d frame"):
            parse_transform(bad, schema)
    spec["fields"]["heading"] = {"kind": "angle", "columns": ["h"]}
    with pytest.raises(SchemaError, match="heading.*1d frame"):
        parse_schema(spec)
