"""Deterministic bundle writing: fixed ZIP metadata, sorted rounded JSON, plain OBJ text."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pydantic
import pytest
import trimesh

from planner.formats.schema import DesignSpec
from planner.samples import bundle_bytes, read_bundle, write_bundle
from planner.samples._bundle import design_json_bytes, obj_text


def _tiny() -> tuple[dict[str, Any], dict[str, trimesh.Trimesh]]:
    meshes = {
        "b": trimesh.creation.box(extents=[1.0, 1.0, 1.0]),
        "a": trimesh.creation.box(extents=[1.0, 1.0, 1.0]),
    }
    meshes["a"].apply_translation([0.1234567891, 0.0, 0.5])
    meshes["b"].apply_translation([1.1234567891, 0.0, 0.5])
    spec = {
        "name": "tiny",
        "site": {"ground_z": 0.0, "radius": 12.3456789},
        "elements": [
            {"id": "b", "mesh": "meshes/b.obj", "support": True},
            {"id": "a", "mesh": "meshes/a.obj", "support": True},
        ],
        "metadata": {"z": 1, "a": [0.1, 2.0000004]},
    }
    return spec, meshes


def test_the_same_design_gives_the_same_bytes(tmp_path: Path) -> None:
    spec, meshes = _tiny()
    write_bundle(tmp_path / "one.zip", spec, meshes)
    write_bundle(tmp_path / "two.zip", spec, meshes)
    assert (tmp_path / "one.zip").read_bytes() == (tmp_path / "two.zip").read_bytes()
    assert bundle_bytes(spec, meshes) == (tmp_path / "one.zip").read_bytes()


def test_zip_entries_are_sorted_with_fixed_metadata(tmp_path: Path) -> None:
    spec, meshes = _tiny()
    write_bundle(tmp_path / "b.zip", spec, meshes)
    with zipfile.ZipFile(tmp_path / "b.zip") as z:
        infos = z.infolist()
    assert [i.filename for i in infos] == ["design.json", "meshes/a.obj", "meshes/b.obj"]
    for info in infos:
        assert info.date_time == (1980, 1, 1, 0, 0, 0)
        assert info.compress_type == zipfile.ZIP_DEFLATED
        assert info.external_attr >> 16 == 0o100644


def test_design_json_is_validated_sorted_and_rounded() -> None:
    spec, _ = _tiny()
    text = design_json_bytes(spec).decode()
    doc = json.loads(text)
    assert text == json.dumps(doc, sort_keys=True, indent=1) + "\n"
    assert doc["site"]["radius"] == 12.345679
    assert doc["metadata"]["a"] == [0.1, 2.0]
    DesignSpec.model_validate(doc)
    model = DesignSpec.model_validate(doc)
    assert DesignSpec.model_validate_json(design_json_bytes(model)) == model
    with pytest.raises(pydantic.ValidationError):
        design_json_bytes({"name": "no elements", "elements": []})


def test_obj_text_has_six_decimals_and_one_based_faces() -> None:
    V = np.array([[0.0, -1e-9, 1.23456789], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    text = obj_text(V, np.array([[0, 1, 2]]), "x")
    assert text.splitlines() == [
        "o x",
        "v 0.000000 0.000000 1.234568",
        "v 1.000000 0.000000 0.000000",
        "v 0.000000 1.000000 0.000000",
        "f 1 2 3",
    ]


def test_read_bundle_round_trips_the_rounded_meshes(tmp_path: Path) -> None:
    spec, meshes = _tiny()
    write_bundle(tmp_path / "b.zip", spec, meshes)
    doc, back = read_bundle(tmp_path / "b.zip")
    assert [e["id"] for e in doc["elements"]] == ["b", "a"]
    for k, mesh in meshes.items():
        np.testing.assert_allclose(back[k].vertices, mesh.vertices, atol=5e-7)
        np.testing.assert_array_equal(back[k].faces, mesh.faces)
        assert back[k].is_volume
