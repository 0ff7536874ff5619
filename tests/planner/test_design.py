"""The Design model on the real designs of shared/ and on small built bundles."""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import pytest
from helpers import SHARED_DESIGNS, box

from planner import GROUND, Design, load_design
from planner.geometry import apply, quat_to_matrix

REAL = ["wall_52", "crossvault_184", "timber_reciprocal_144"]
TIMBER = {"supports": ("b068", "b082")}


@functools.cache
def _load(src: Path, **kwargs: object) -> Design:
    return load_design(src, **kwargs)


def reference_pairs(name: str) -> set[frozenset[str]]:
    doc = json.loads((SHARED_DESIGNS / name / "elements.json").read_text())
    out = set()
    for c in doc["contacts"]:
        a, b = (c["a"], c["b"]) if "a" in c else c["elements"]
        out.add(frozenset((a, b)))
    return out


@pytest.mark.parametrize("name", REAL)
@pytest.mark.parametrize("layout", ["folder", "glb"])
def test_real_designs_match_their_contact_lists(name: str, layout: str) -> None:
    src = SHARED_DESIGNS / name if layout == "folder" else SHARED_DESIGNS / name / "design.glb"
    kwargs: dict[str, object] = {}
    if name.startswith("timber"):
        kwargs = {**TIMBER, "overlaps": "joints" if layout == "glb" else "file"}
    design = _load(src, **kwargs)
    doc = json.loads((SHARED_DESIGNS / name / "elements.json").read_text())
    assert len(design.elements) == doc["n_elements"]
    assert {frozenset((c.a, c.b)) for c in design.contacts} == reference_pairs(name)
    assert len(design.components) == 1
    if "area_m2" in doc["contacts"][0]:
        ref = {frozenset((c["a"], c["b"])): c["area_m2"] for c in doc["contacts"]}
        for c in design.contacts:
            assert c.area == pytest.approx(ref[frozenset((c.a, c.b))], abs=1e-3)
    marked = {e["id"] for e in doc["elements"] if e["is_support"]} | set(kwargs.get("supports", ()))
    assert set(design.supports) >= marked if layout == "glb" else set(design.supports) == marked


def test_wall_poses_follow_the_file_convention() -> None:
    design = _load(SHARED_DESIGNS / "wall_52")
    doc = json.loads((SHARED_DESIGNS / "wall_52" / "elements.json").read_text())
    e = doc["elements"][7]
    el = design.element(e["id"])
    R = quat_to_matrix(np.array(e["pose"]["quaternion_wxyz"]))
    np.testing.assert_allclose(el.T_world_element[:3, :3], R, atol=1e-9)
    np.testing.assert_allclose(el.T_world_element[:3, 3], e["pose"]["position"], atol=1e-9)
    assert el.volume == pytest.approx(e["volume_m3"], rel=1e-6)
    # stone by default for masonry: 2500 kg/m³
    assert el.mass == pytest.approx(2500 * e["volume_m3"], rel=1e-6)


def test_glb_and_folder_give_the_same_world_geometry() -> None:
    a = _load(SHARED_DESIGNS / "crossvault_184")
    b = _load(SHARED_DESIGNS / "crossvault_184" / "design.glb")
    for ea in a.elements[:20]:
        eb = b.element(ea.id)
        np.testing.assert_allclose(ea.aabb_world, eb.aabb_world, atol=1e-6)
        assert ea.volume == pytest.approx(eb.volume, rel=1e-6)  # GLB: timber by default


def test_contact_interfaces_lie_in_both_faces(make_bundle, stack) -> None:
    design = load_design(make_bundle(stack, support={"base"}))
    (c,) = design.contacts
    assert (c.a, c.b) == ("base", "top")
    assert c.kind == "face"
    assert c.area == pytest.approx(0.8)  # 1 × 1 overlapped by a cube shifted 0.2 m
    (iface,) = c.interfaces
    np.testing.assert_allclose(iface.normal, [0, 0, 1], atol=1e-9)  # from base into top
    np.testing.assert_allclose(iface.polygon[:, 2], 1.0, atol=1e-9)
    np.testing.assert_allclose(iface.point, [0.1, 0, 1.0], atol=1e-9)
    (g,) = design.ground_contacts
    assert g.a == "base" and g.b == GROUND and g.area == pytest.approx(1.0)
    assert design.element("base").on_ground and not design.element("top").on_ground
    assert design.supports == ("base",)


def test_derived_frame_is_centroid_and_principal_axes(make_bundle) -> None:
    beam = box((3, 0.2, 0.4), (0, 0, 0.2))
    R = quat_to_matrix(np.array([np.cos(0.3), 0, 0, np.sin(0.3)]))  # 0.6 rad about z
    beam.vertices = apply(
        np.block([[R, np.zeros((3, 1))], [np.zeros((1, 3)), np.eye(1)]]), beam.vertices
    )
    design = load_design(make_bundle({"beam": beam}))
    e = design.element("beam")
    np.testing.assert_allclose(e.T_world_element[:3, 3], [0, 0, 0.2], atol=1e-9)
    x_axis = e.T_world_element[:3, 0]
    assert abs(x_axis @ R[:, 0]) == pytest.approx(1.0, abs=1e-9)  # x along the beam
    np.testing.assert_allclose(np.ptp(e.vertices, axis=0), [3, 0.4, 0.2], atol=1e-9)
    assert e.mass == pytest.approx(450 * 3 * 0.2 * 0.4)  # timber by default


@pytest.mark.parametrize(
    ("units", "scale"), [("mm", 1e-3), ("cm", 1e-2), ("in", 0.0254), ("ft", 0.3048)]
)
def test_units_are_converted_to_metres(make_bundle, units: str, scale: float) -> None:
    s = 1 / scale
    meshes = {"a": box((s, s, s), (0, 0, s / 2)), "b": box((s, s, s), (0, 0, 1.5 * s))}
    design = load_design(make_bundle(meshes, units=units, site={"ground_z": 0}))
    np.testing.assert_allclose(design.bbox, [[-0.5, -0.5, 0], [0.5, 0.5, 2]], atol=1e-9)
    assert design.contacts[0].area == pytest.approx(1.0)


def test_y_up_files_are_turned_to_z_up(make_bundle) -> None:
    # In the file: a 1 × 3 × 1 column standing along +y on the plane y = 0.
    meshes = {"col": box((1, 3, 1), (0, 1.5, 0)), "cap": box((1, 1, 1), (0, 3.5, 0))}
    design = load_design(make_bundle(meshes, up_axis="y", site={"ground_z": 0}))
    np.testing.assert_allclose(
        design.element("col").aabb_world, [[-0.5, -0.5, 0], [0.5, 0.5, 3]], atol=1e-9
    )
    assert design.element("col").on_ground
    assert [(c.a, c.b) for c in design.contacts] == [("cap", "col")]


def test_explicit_pose_and_mass(make_bundle) -> None:
    cube = box((1, 1, 1))
    elements = [
        {
            "id": "a",
            "mesh": "meshes/a.obj",
            "pose": {"position": [2, 0, 0.5], "quaternion_wxyz": [2, 0, 0, 0]},
            "mass": 123.0,
        }
    ]
    design = load_design(make_bundle({"a": cube}, elements=elements))
    e = design.element("a")
    np.testing.assert_allclose(e.T_world_element[:3, 3], [2, 0, 0.5])
    np.testing.assert_allclose(e.com_world, [2, 0, 0.5], atol=1e-12)
    assert e.mass == 123.0 and e.on_ground


def test_density_and_material(make_bundle) -> None:
    meshes = {"a": box((1, 1, 1), (0, 0, 0.5)), "b": box((1, 1, 1), (0, 0, 1.5))}
    elements = [
        {"id": "a", "mesh": "meshes/a.obj", "material": "concrete"},
        {"id": "b", "mesh": "meshes/b.obj", "density": 1000.0},
    ]
    design = load_design(make_bundle(meshes, elements=elements))
    assert design.element("a").mass == pytest.approx(2400.0)
    assert design.element("b").mass == pytest.approx(1000.0)


def test_summary_figures(make_bundle, stack) -> None:
    s = load_design(make_bundle(stack)).summary()
    assert s["elements"] == 2 and s["supports"] == 1 and s["contacts"] == 1
    assert s["components"] == 1 and s["degree_max"] == 1
    assert s["total_mass_kg"] == pytest.approx(900.0)


def test_zip_and_folder_are_the_same_bundle(make_bundle, stack, tmp_path: Path) -> None:
    from helpers import zip_folder

    folder = make_bundle(stack)
    a = load_design(folder)
    b = load_design(zip_folder(folder, tmp_path / "b.zip"))
    assert a.content_hash == b.content_hash
    assert [e.id for e in a.elements] == [e.id for e in b.elements]


@pytest.mark.parametrize(
    ("bundle", "elements", "contacts", "on_ground"),
    [
        pytest.param("pavilion-376.zip", 376, 1006, 14, marks=pytest.mark.slow),  # 3 s
        ("arch-15.zip", 15, 14, 2),
        ("wall-40.zip", 40, 95, 4),
        ("dome-120.zip", 120, 220, 20),
        ("vault-49.zip", 49, 120, 10),
    ],
)
def test_committed_samples_load_as_one_connected_structure(
    bundle: str, elements: int, contacts: int, on_ground: int
) -> None:
    from helpers import REPO

    design = _load(REPO / "samples" / bundle)
    assert len(design.elements) == elements and len(design.contacts) == contacts
    assert len(design.components) == 1 and not design.warnings
    assert sum(e.on_ground for e in design.elements) == on_ground
    assert all(c.kind == "face" and c.area > 0 for c in design.contacts)
