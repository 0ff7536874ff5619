"""The contact detector (planner/contacts.py): overlay robustness, tilted faces far from the
origin, overlaps within and beyond the tolerance."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st


def test_equal_faces_whose_vertices_differ_by_rounding_touch() -> None:
    """Two voussoirs of the vault's first course share a face whose vertices differ by 1e-17 m
    (cos and sin of the ring angle): the floating overlay of GEOS 3.14 found no overlap there,
    and the pair was missing from the contact graph; its mirror image at the last course was not."""
    from helpers import REPO

    from planner import load_design

    design = load_design(REPO / "samples" / "vault-49.zip")
    area = {frozenset((c.a, c.b)): sum(i.area for i in c.interfaces) for c in design.contacts}
    first, last = frozenset(("k00-b02", "k00-b03")), frozenset(("k08-b02", "k08-b03"))
    assert first in area and last in area
    assert area[first] == pytest.approx(area[last], rel=1e-9)
    assert area[first] == pytest.approx(0.2005, abs=1e-4)
    # The vault is symmetric course for course: the first and the last have the same contacts.
    degree = {e.id: 0 for e in design.elements}
    for c in design.contacts:
        degree[c.a] += 1
        degree[c.b] += 1
    assert [degree[f"k00-b{i:02d}"] for i in range(5)] == [
        degree[f"k08-b{i:02d}"] for i in range(5)
    ]


def _tilted(mesh, theta: float, about) -> object:
    """The mesh turned by ``theta`` (rad) about the y axis through the point ``about``."""
    import numpy as np

    c, s = np.cos(theta), np.sin(theta)
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    out = mesh.copy()
    out.vertices = (np.asarray(mesh.vertices) - about) @ R.T + about
    return out


def test_faces_a_degree_and_a_half_apart_ten_metres_up_overlap_by_their_true_area(
    make_bundle,
) -> None:
    """Two 0.6 m blocks, the upper one's bed face turned by 1.5° about its centre, which sits
    on the lower one's top face 10 m above the origin. Projected on the plane midway between
    the two faces, each face is 0.6 cos(0.75°) by 0.6 and they coincide: that is the
    interface. Mapping one face's outline into the other's plane needs the translation too
    (the plane's offset times the sine of the angle): without it the upper outline would move
    by 26 cm here and the overlap shrink to 0.2 m²."""
    from helpers import box

    from planner import load_design

    theta = np.radians(1.5)
    joint, half = np.array([0.0, 0.0, 10.0]), np.array([0.0, 0.0, 0.25])
    meshes = {
        "a": box((0.6, 0.6, 0.5), joint - half),
        "b": _tilted(box((0.6, 0.6, 0.5), joint + half), theta, joint),
    }
    design = load_design(make_bundle(meshes, support={"a"}, site={"ground_z": 9.5}))
    (c,) = design.contacts
    assert (c.a, c.b) == ("a", "b") and c.kind == "face"
    assert c.area == pytest.approx(0.36 * np.cos(theta / 2), abs=1e-6)
    (iface,) = c.interfaces
    np.testing.assert_allclose(iface.normal, [np.sin(theta / 2), 0, np.cos(theta / 2)], atol=1e-9)
    np.testing.assert_allclose(iface.point, joint, atol=1e-9)
    # The tilted bed dips into the block below by up to 0.3 sin(1.5°) at one edge: a wedge
    # whose mean thickness is half that, within the overlap tolerance.
    assert c.depth == pytest.approx(0.15 * np.sin(theta), rel=0.05)


def _element(mesh, eid: str):
    from planner.design import Element

    V = np.asarray(mesh.vertices, dtype=float)
    return Element(
        eid, eid, V, np.asarray(mesh.faces, dtype=np.int64), np.eye(4), 1.0, 1.0,
        V.mean(axis=0), "stone", False, False,
    )  # fmt: skip


@settings(max_examples=40, deadline=None)
@given(
    theta=st.floats(0.0, np.radians(5)),
    shift=st.floats(0.0, 0.4),
    q=st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1),
    t=st.lists(st.floats(-40, 40), min_size=3, max_size=3),
)
def test_the_interface_of_a_tilted_pair_anywhere_has_its_true_area(
    theta: float, shift: float, q: list[float], t: list[float]
) -> None:
    """A 0.6 m face on another, shifted by ``shift`` and turned by ``theta`` about its own
    centre, the pair moved rigidly anywhere within 40 m of the origin: the interface is the
    overlap on the mid-plane, 0.6 (0.6 - shift) cos(theta / 2), wherever the pair is."""
    from helpers import box

    from planner.contact_config import ContactConfig
    from planner.contacts import face_interfaces
    from planner.geometry import quat_to_matrix
    from planner.patches import element_patches

    R = quat_to_matrix(np.asarray(q) / np.linalg.norm(q))
    lower = box((0.6, 0.6, 0.5), (0.0, 0.0, -0.25))
    upper = _tilted(box((0.6, 0.6, 0.5), (shift, 0.0, 0.25)), theta, np.array([shift, 0, 0]))
    for m in (lower, upper):
        m.vertices = np.asarray(m.vertices) @ R.T + np.asarray(t)
    cfg = ContactConfig()
    found = face_interfaces(
        element_patches(_element(lower, "a"), cfg), element_patches(_element(upper, "b"), cfg), cfg
    )
    assert sum(i.area for i in found) == pytest.approx(
        0.6 * (0.6 - shift) * np.cos(theta / 2), abs=1e-6
    )
    for i in found:
        assert i.normal @ (R @ [0, 0, 1]) == pytest.approx(np.cos(theta / 2), abs=1e-9)


def test_neighbours_overlapping_within_the_tolerance_touch_and_carry_their_depth(
    make_bundle,
) -> None:
    from helpers import box

    from planner import load_design

    meshes = {"a": box((1, 1, 1), (0, 0, 0.5)), "b": box((1, 1, 1), (0.3, 0, 1.492))}  # 8 mm in
    design = load_design(make_bundle(meshes))
    (c,) = design.contacts
    assert c.kind == "face" and c.depth == pytest.approx(0.008, abs=1e-6)
    (iface,) = c.interfaces
    assert iface.gap == pytest.approx(-0.008, abs=1e-9) and iface.area == pytest.approx(0.7)
    np.testing.assert_allclose(iface.point[2], 0.996, atol=1e-9)  # midway between the faces
    s = design.summary()
    assert s["overlaps"] == [{"a": "a", "b": "b", "kind": "face", "depth_mm": 8.0}]
    assert s["tolerances"]["overlap_tolerance_mm"] == 12.0


def _three_deep(make_bundle):
    from helpers import box

    meshes = {
        "a": box((1, 1, 1), (0, 0, 0.5)),
        "b": box((1, 1, 1), (0.3, 0, 1.48)),  # 20 mm into a
        "c": box((1, 1, 1), (3, 0, 0.5)),
        "d": box((1, 1, 1), (3.3, 0, 1.4697)),  # 30.3 mm into c
    }
    return make_bundle(meshes)


def test_every_pair_deeper_than_the_tolerance_is_named_with_its_depth(make_bundle) -> None:
    from planner import load_design
    from planner.errors import InterpenetrationError, OverlapPair

    with pytest.raises(InterpenetrationError) as err:
        load_design(_three_deep(make_bundle))
    e = err.value
    assert e.code == "elements-interpenetrate" and e.tolerance == pytest.approx(0.012)
    assert [(p.a, p.b) for p in e.pairs] == [("c", "d"), ("a", "b")]  # deepest first
    assert all(isinstance(p, OverlapPair) for p in e.pairs)
    assert [round(p.depth * 1e3, 1) for p in e.pairs] == [30.3, 20.0]
    text = str(e)
    assert (
        "2 pairs" in text and "'c' and 'd' by 30.3 mm" in text and "'a' and 'b' by 20.0 mm" in text
    )
    assert "overlap_tolerance" in text and "12.0 mm" in text and "above 30.3 mm" in text
    problem = e.to_problem()
    assert [(p["a"], p["b"], p["depth_mm"]) for p in problem["pairs"]] == [
        ("c", "d", 30.3),
        ("a", "b", 20.0),
    ]
    assert {problem["element"], *problem["others"]} == {"a", "b", "c", "d"}


def test_the_overlap_tolerance_is_a_keyword_of_the_loader(make_bundle) -> None:
    from planner import load_design
    from planner.errors import InterpenetrationError, SchemaError

    src = _three_deep(make_bundle)
    with pytest.raises(InterpenetrationError) as err:
        load_design(src, overlap_tolerance=0.025)
    assert [(p.a, p.b) for p in err.value.pairs] == [("c", "d")]
    design = load_design(src, overlap_tolerance=0.035, plane_tolerance=None)
    assert design.contact_config.overlap_tolerance == 0.035
    assert design.contact_config.plane_tolerance == 0.01  # None keeps the default
    assert [(c.a, c.b, round(c.depth, 4)) for c in design.contacts] == [
        ("a", "b", 0.02),
        ("c", "d", 0.0303),
    ]
    with pytest.raises(SchemaError) as bad:
        load_design(src, angle_tolerance=-1.0)
    assert bad.value.code == "tolerance-invalid" and bad.value.field == "angle_tolerance"


def test_a_block_resting_on_one_edge_of_its_bed_is_on_the_ground(make_bundle) -> None:
    """A 1 m block turned by 3° about one edge of its bed: that edge is on the ground, the
    bed's centre 26 mm above it. It stands on the ground, and the interface says how far off
    its bed is there."""
    from helpers import box

    from planner import GROUND, load_design

    theta = np.radians(3)
    block = _tilted(box((1, 1, 0.5), (0.5, 0, 0.25)), -theta, np.array([0.0, 0.0, 0.0]))
    design = load_design(make_bundle({"a": block}, site={"ground_z": 0.0}))
    (g,) = design.ground_contacts
    assert g.b == GROUND and design.element("a").on_ground
    (iface,) = g.interfaces
    assert iface.gap == pytest.approx(0.5 * np.sin(theta), abs=1e-6)
    assert iface.area == pytest.approx(np.cos(theta), abs=1e-6)  # the bed's footprint
