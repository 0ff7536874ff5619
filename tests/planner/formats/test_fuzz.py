"""Fuzzing the loaders: random bytes, truncated files, mutated JSON only raise DesignError."""

from __future__ import annotations

import io
import json
import zipfile

import pytest
from helpers import SHARED_DESIGNS, box, obj_bytes
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import load_design
from planner.errors import DesignError

FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
WALL_GLB = (SHARED_DESIGNS / "wall_52" / "design.glb").read_bytes()


def _bundle(doc: object, meshes: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("design.json", json.dumps(doc))
        for name, data in meshes.items():
            zf.writestr(name, data)
    return buf.getvalue()


def _loads_or_design_error(data: bytes, filename: str) -> None:
    try:
        load_design(data, filename=filename)
    except DesignError as exc:
        assert str(exc)  # every error says something


@FUZZ
@given(data=st.binary(max_size=2048), name=st.sampled_from(["x.zip", "x.glb", "x.3dm", "x.json"]))
def test_random_bytes(data: bytes, name: str) -> None:
    _loads_or_design_error(data, name)


@FUZZ
@given(cut=st.integers(min_value=0, max_value=len(WALL_GLB) - 1))
def test_truncated_glb(cut: int) -> None:
    _loads_or_design_error(WALL_GLB[:cut], "design.glb")


CUBES = {
    "meshes/a.obj": obj_bytes(box((1, 1, 1), (0, 0, 0.5))),
    "meshes/b.obj": obj_bytes(box((1, 1, 1))),  # in its own frame: b has a pose
}
GOOD = {
    "elements": [
        {"id": "a", "mesh": "meshes/a.obj", "support": True},
        {"id": "b", "mesh": "meshes/b.obj", "pose": {"position": [0, 0, 1.5]}},
    ]
}
GOOD_ZIP = _bundle(GOOD, CUBES)

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**6), 10**6)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=10),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=10,
)


@FUZZ
@given(
    path=st.sampled_from(
        [
            ("elements", 0, "id"),
            ("elements", 0, "mesh"),
            ("elements", 1, "pose"),
            ("elements", 1, "pose", "position"),
            ("elements", 1, "mass"),
            ("elements", 0, "support"),
            ("units",),
            ("up_axis",),
            ("site",),
            ("joints",),
            ("elements",),
            ("elements", 1),
        ]
    ),
    value=json_values,
)
def test_mutated_design_json(path: tuple[object, ...], value: object) -> None:
    doc = json.loads(json.dumps(GOOD))
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    _loads_or_design_error(_bundle(doc, CUBES), "x.zip")


@FUZZ
@given(cut=st.integers(min_value=0, max_value=len(GOOD_ZIP) - 1))
def test_truncated_zip(cut: int) -> None:
    _loads_or_design_error(GOOD_ZIP[:cut], "x.zip")


@FUZZ
@given(data=st.binary(max_size=512))
def test_random_mesh_bytes(data: bytes) -> None:
    _loads_or_design_error(_bundle(GOOD, {**CUBES, "meshes/b.obj": data}), "x.zip")


def test_the_unmutated_bundle_loads() -> None:
    design = load_design(GOOD_ZIP, filename="x.zip")
    assert len(design.contacts) == 1


@pytest.mark.parametrize("name", ["x.stl", "x.ply"])
def test_random_bytes_as_other_mesh_types(name: str) -> None:
    doc = {"elements": [{"id": "a", "mesh": f"meshes/{name}", "support": True}]}
    with pytest.raises(DesignError):
        load_design(_bundle(doc, {f"meshes/{name}": b"\x00\x01garbage" * 20}), filename="b.zip")
