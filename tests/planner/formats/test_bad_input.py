"""Every kind of bad input gives a typed error that names the element and field."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import box, obj_bytes, zip_bytes, zip_folder

from planner import load_design
from planner.errors import (
    DesignError,
    GeometryError,
    MeshError,
    SchemaError,
    UnsafeArchiveError,
    UnsupportedFormatError,
)


def _design_json(**over: object) -> bytes:
    doc = {"elements": [{"id": "a", "mesh": "meshes/a.obj", "support": True}], **over}
    return json.dumps(doc).encode()


def test_unknown_format() -> None:
    with pytest.raises(UnsupportedFormatError) as err:
        load_design(b"hello, this is not a design", filename="notes.txt")
    assert err.value.field == "notes.txt"
    assert "not a design we read" in str(err.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(UnsupportedFormatError, match="no such file"):
        load_design(tmp_path / "nothing.zip")


def test_zip_with_parent_path() -> None:
    data = zip_bytes({"design.json": _design_json(), "../evil.obj": b"v 0 0 0"})
    with pytest.raises(UnsafeArchiveError) as err:
        load_design(data, filename="x.zip")
    assert err.value.code == "zip-unsafe-path" and err.value.field == "../evil.obj"


def test_zip_with_absolute_path() -> None:
    data = zip_bytes({"design.json": _design_json(), "/etc/passwd": b"x"})
    with pytest.raises(UnsafeArchiveError) as err:
        load_design(data, filename="x.zip")
    assert err.value.code == "zip-unsafe-path"


def test_zip_with_symlink() -> None:
    data = zip_bytes({"design.json": _design_json()}, links={"meshes/a.obj": "/etc/passwd"})
    with pytest.raises(UnsafeArchiveError) as err:
        load_design(data, filename="x.zip")
    assert err.value.code == "zip-link" and err.value.field == "meshes/a.obj"


def test_zip_bomb_is_capped_while_reading() -> None:
    data = zip_bytes({"design.json": _design_json(), "meshes/a.obj": b"\0" * (8 * 2**20)})
    assert len(data) < 64 * 1024  # it compresses to almost nothing
    with pytest.raises(UnsafeArchiveError) as err:
        load_design(data, filename="x.zip", max_unpacked_bytes=2**20)
    assert err.value.code == "zip-too-large" and err.value.field == "meshes/a.obj"


def test_zip_with_too_many_files() -> None:
    data = zip_bytes({f"f{i}.txt": b"" for i in range(30)})
    with pytest.raises(UnsafeArchiveError) as err:
        load_design(data, filename="x.zip", max_files=20)
    assert err.value.code == "zip-too-many-files"


def test_damaged_zip() -> None:
    data = zip_bytes({"design.json": _design_json()})
    with pytest.raises(UnsafeArchiveError) as err:
        load_design(data[: len(data) // 2], filename="x.zip")
    assert err.value.code == "zip-damaged"


def test_bundle_without_design_json() -> None:
    with pytest.raises(UnsupportedFormatError) as err:
        load_design(zip_bytes({"readme.txt": b"hi"}), filename="x.zip")
    assert err.value.field == "design.json"


def test_design_json_not_json(make_bundle, stack) -> None:
    folder = make_bundle(stack)
    (folder / "design.json").write_text("{ not json")
    with pytest.raises(SchemaError) as err:
        load_design(folder)
    assert err.value.code == "json-invalid" and err.value.field == "design.json"


def test_mesh_does_not_parse(make_bundle) -> None:
    elements = [{"id": "slab", "mesh": "meshes/slab.ply", "support": True}]
    folder = make_bundle({}, elements=elements, raw_files={"meshes/slab.ply": b"garbage bytes"})
    with pytest.raises(MeshError) as err:
        load_design(folder)
    assert err.value.element == "slab" and err.value.field == "elements[0].mesh"
    assert err.value.code == "mesh-unparsable"


@pytest.mark.parametrize("content", [b"", b"this is text, not an OBJ", b"v 0 0 0\nv 1 0 0\n"])
def test_empty_mesh(make_bundle, content: bytes) -> None:
    elements = [{"id": "e7", "mesh": "meshes/e7.obj"}]
    folder = make_bundle({}, elements=elements, raw_files={"meshes/e7.obj": content})
    with pytest.raises(MeshError) as err:
        load_design(folder)
    assert err.value.element == "e7" and err.value.code == "mesh-empty"


def test_degenerate_mesh(make_bundle) -> None:
    flat = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\nf 3 2 1\nf 4 3 1\n"
    elements = [{"id": "sheet", "mesh": "meshes/sheet.obj"}]
    folder = make_bundle({}, elements=elements, raw_files={"meshes/sheet.obj": flat})
    with pytest.raises(MeshError) as err:
        load_design(folder)
    assert err.value.element == "sheet" and err.value.code == "mesh-degenerate"


def test_nan_coordinates_in_mesh(make_bundle) -> None:
    bad = obj_bytes(box((1, 1, 1))).replace(b"v -0.5", b"v nan", 1)
    elements = [{"id": "b1", "mesh": "meshes/b1.obj"}]
    folder = make_bundle({}, elements=elements, raw_files={"meshes/b1.obj": bad})
    with pytest.raises(MeshError) as err:
        load_design(folder)
    assert err.value.element == "b1" and err.value.code == "mesh-not-finite"


def test_infinite_position(make_bundle, stack) -> None:
    elements = [
        {"id": "base", "mesh": "meshes/base.obj"},
        {"id": "top", "mesh": "meshes/top.obj", "pose": {"position": [0, 0, float("inf")]}},
    ]
    with pytest.raises(SchemaError) as err:
        load_design(make_bundle(stack, elements=elements))
    assert err.value.element == "top" and err.value.field == "elements[1].pose.position"


def test_zero_quaternion(make_bundle, stack) -> None:
    pose = {"position": [0, 0, 1.5], "quaternion_wxyz": [0, 0, 0, 0]}
    elements = [
        {"id": "base", "mesh": "meshes/base.obj"},
        {"id": "top", "mesh": "meshes/top.obj", "pose": pose},
    ]
    with pytest.raises(SchemaError) as err:
        load_design(make_bundle(stack, elements=elements))
    assert err.value.element == "top"
    assert err.value.field == "elements[1].pose.quaternion_wxyz"
    assert "zero" in str(err.value)


def test_duplicate_ids(make_bundle, stack) -> None:
    elements = [
        {"id": "base", "mesh": "meshes/base.obj"},
        {"id": "base", "mesh": "meshes/top.obj"},
    ]
    with pytest.raises(SchemaError) as err:
        load_design(make_bundle(stack, elements=elements))
    assert err.value.element == "base" and err.value.code == "duplicate-id"
    assert err.value.field == "elements[1].id"


def test_missing_mesh_file(make_bundle, stack) -> None:
    elements = [
        {"id": "base", "mesh": "meshes/base.obj"},
        {"id": "top", "mesh": "meshes/missing.obj"},
    ]
    with pytest.raises(MeshError) as err:
        load_design(make_bundle(stack, elements=elements))
    assert err.value.element == "top" and err.value.code == "mesh-missing"
    assert err.value.field == "elements[1].mesh"


def test_unsupported_mesh_type(make_bundle, stack) -> None:
    elements = [{"id": "base", "mesh": "meshes/base.step"}]
    with pytest.raises(MeshError) as err:
        load_design(make_bundle(stack, elements=elements))
    assert err.value.element == "base" and err.value.code == "mesh-unsupported"


def test_interpenetrating_elements_are_both_named(make_bundle) -> None:
    meshes = {
        "b": box((1, 1, 1), (0, 0, 0.5)),
        "c": box((1, 1, 1), (2, 0, 0.5)),
        "a": box((1, 1, 1), (0.3, 0, 1.4)),  # 10 cm into b
    }
    with pytest.raises(GeometryError) as err:
        load_design(make_bundle(meshes))
    assert err.value.code == "elements-interpenetrate"
    assert {err.value.element, *err.value.others} == {"a", "b"}
    assert "'a'" in str(err.value) and "'b'" in str(err.value) and "100.0 mm" in str(err.value)


def test_overlap_declared_as_joint_is_accepted(make_bundle) -> None:
    meshes = {"b": box((1, 1, 1), (0, 0, 0.5)), "a": box((1, 1, 1), (0.3, 0, 1.4))}
    joints = [{"a": "a", "b": "b", "type": "lap"}]
    design = load_design(make_bundle(meshes, joints=joints))
    (c,) = design.contacts
    assert c.kind == "joint" and c.joint_type == "lap" and c.depth == pytest.approx(0.1)
    (iface,) = c.interfaces
    assert iface.area == pytest.approx(0.7)  # the lap's section: 0.7 m × 1 m
    np.testing.assert_allclose(iface.normal, [0, 0, -1], atol=1e-6)  # from a (above) into b
    np.testing.assert_allclose(iface.point, [0.15, 0, 0.95], atol=1e-6)


def test_touching_within_tolerance_is_not_an_overlap(make_bundle) -> None:
    meshes = {"b": box((1, 1, 1), (0, 0, 0.5)), "a": box((1, 1, 1), (0.3, 0, 1.499))}
    design = load_design(make_bundle(meshes))
    (c,) = design.contacts
    assert c.kind == "face" and c.area == pytest.approx(0.7, rel=1e-3)


def test_no_support_and_nothing_on_the_ground(make_bundle, stack) -> None:
    with pytest.raises(GeometryError) as err:
        load_design(make_bundle(stack, site={"ground_z": -1.0}))
    assert err.value.code == "no-support" and err.value.field == "elements"
    assert "'base'" in str(err.value)  # the lowest element is suggested


def test_element_below_ground(make_bundle, stack) -> None:
    with pytest.raises(GeometryError) as err:
        load_design(make_bundle(stack, site={"ground_z": 0.3}))
    assert err.value.element == "base" and err.value.code == "element-below-ground"


def test_element_far_outside_the_site(make_bundle) -> None:
    meshes = {f"w{i}": box((1, 1, 1), (1.0 * i, 0, 0.5)) for i in range(6)}
    meshes["typo"] = box((1, 1, 1), (4000.0, 0, 0.5))  # mm typed as m
    with pytest.raises(GeometryError) as err:
        load_design(make_bundle(meshes))
    assert err.value.element == "typo" and err.value.code == "element-outside-site"


@pytest.mark.parametrize(
    ("element", "value", "field"),
    [
        ({"mass": -3}, "top", "elements[1].mass"),
        ({"support": "maybe"}, "top", "elements[1].support"),
        ({"colour": "red"}, "top", "elements[1].colour"),
    ],
)
def test_schema_errors_name_the_field(make_bundle, stack, element, value, field) -> None:
    elements = [
        {"id": "base", "mesh": "meshes/base.obj"},
        {"id": "top", "mesh": "meshes/top.obj", **element},
    ]
    with pytest.raises(SchemaError) as err:
        load_design(make_bundle(stack, elements=elements))
    assert err.value.element == value and err.value.field == field


def test_unknown_units(make_bundle, stack) -> None:
    with pytest.raises(SchemaError) as err:
        load_design(make_bundle(stack, units="furlong"))
    assert err.value.field == "units"


def test_unknown_material(make_bundle, stack) -> None:
    elements = [
        {"id": "base", "mesh": "meshes/base.obj"},
        {"id": "top", "mesh": "meshes/top.obj", "material": "unobtainium"},
    ]
    with pytest.raises(SchemaError) as err:
        load_design(make_bundle(stack, elements=elements))
    assert err.value.element == "top" and err.value.code == "material-unknown"


def test_joint_naming_an_unknown_element(make_bundle, stack) -> None:
    with pytest.raises(SchemaError) as err:
        load_design(make_bundle(stack, joints=[{"a": "base", "b": "ghost"}]))
    assert err.value.element == "ghost" and err.value.field == "joints[0]"


def test_truncated_glb() -> None:
    from helpers import SHARED_DESIGNS

    data = (SHARED_DESIGNS / "wall_52" / "design.glb").read_bytes()
    with pytest.raises(DesignError):
        load_design(data[: len(data) // 3], filename="design.glb")


def test_damaged_3dm() -> None:
    with pytest.raises(SchemaError) as err:
        load_design(b"3D Geometry File Format  garbage" + b"\0" * 64, filename="x.3dm")
    assert err.value.field == "design.3dm"


def test_unknown_support_option(make_bundle, stack) -> None:
    with pytest.raises(SchemaError) as err:
        load_design(make_bundle(stack), supports=("nope",))
    assert err.value.element == "nope"


def test_errors_become_problem_documents(make_bundle, stack, tmp_path: Path) -> None:
    elements = [{"id": "base", "mesh": "meshes/base.obj"}, {"id": "top", "mesh": "x.obj"}]
    with pytest.raises(DesignError) as err:
        load_design(zip_folder(make_bundle(stack, elements=elements), tmp_path / "b.zip"))
    problem = err.value.to_problem()
    assert problem["element"] == "top" and problem["field"] == "elements[1].mesh"
    assert problem["code"] == "mesh-missing" and "top" in problem["detail"]
