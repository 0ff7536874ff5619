"""Rhino .3dm designs written with rhino3dm: mesh objects, names, layers, units, user strings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rhino3dm
from helpers import box

from planner import load_design
from planner.errors import MeshError


def _rhino_mesh(
    size: tuple[float, float, float], center: tuple[float, float, float]
) -> rhino3dm.Mesh:
    m = box(size, center)
    mesh = rhino3dm.Mesh()
    for x, y, z in m.vertices:
        mesh.Vertices.Add(float(x), float(y), float(z))
    for a, b, c in m.faces:
        mesh.Faces.AddFace(int(a), int(b), int(c))
    return mesh


def _write(
    path: Path, unit: rhino3dm.UnitSystem, objects: list[tuple[rhino3dm.Mesh, str, dict[str, str]]]
) -> Path:
    model = rhino3dm.File3dm()
    model.Settings.ModelUnitSystem = unit
    layer = rhino3dm.Layer()
    layer.Name = "Blocks"
    index = model.Layers.Add(layer)
    for mesh, name, user in objects:
        attrs = rhino3dm.ObjectAttributes()
        attrs.LayerIndex = index
        if name:
            attrs.Name = name
        for k, v in user.items():
            attrs.SetUserString(k, v)
        model.Objects.AddMesh(mesh, attrs)
    assert model.Write(str(path), 7)
    return path


def test_3dm_in_millimetres(tmp_path: Path) -> None:
    path = _write(
        tmp_path / "stack.3dm",
        rhino3dm.UnitSystem.Millimeters,
        [
            (_rhino_mesh((1000, 1000, 1000), (0, 0, 500)), "base", {"support": "true"}),
            (_rhino_mesh((1000, 1000, 1000), (0, 0, 1500)), "", {"mass": "42"}),
        ],
    )
    design = load_design(path)
    assert [e.id for e in design.elements] == ["base", "Blocks#1"]
    np.testing.assert_allclose(design.bbox, [[-0.5, -0.5, 0], [0.5, 0.5, 2]], atol=1e-9)
    assert design.element("base").marked_support
    assert design.element("Blocks#1").mass == pytest.approx(42.0)
    assert design.contacts[0].area == pytest.approx(1.0)
    assert design.source_format == "3dm"


def test_3dm_from_bytes(tmp_path: Path) -> None:
    path = _write(
        tmp_path / "one.3dm",
        rhino3dm.UnitSystem.Meters,
        [(_rhino_mesh((1, 1, 1), (0, 0, 0.5)), "a", {})],
    )
    design = load_design(path.read_bytes(), filename="upload.3dm")
    assert len(design.elements) == 1 and design.element("a").on_ground


def test_3dm_without_meshes(tmp_path: Path) -> None:
    model = rhino3dm.File3dm()
    model.Objects.AddPoint(0, 0, 0)
    model.Write(str(tmp_path / "points.3dm"), 7)
    with pytest.raises(MeshError) as err:
        load_design(tmp_path / "points.3dm")
    assert err.value.code == "mesh-empty"
