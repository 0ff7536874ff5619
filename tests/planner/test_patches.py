"""Planar patches of an element (planner/patches.py): one fitted plane per face of a mesh."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from helpers import box
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.contact_config import ContactConfig
from planner.design import Element
from planner.patches import element_patches


def element(mesh: trimesh.Trimesh, eid: str = "e") -> Element:
    """An element whose mesh is given in world coordinates (identity pose)."""
    V = np.asarray(mesh.vertices, dtype=float)
    return Element(
        id=eid,
        name=eid,
        vertices=V,
        faces=np.asarray(mesh.faces, dtype=np.int64),
        T_world_element=np.eye(4),
        mass=1.0,
        volume=1.0,
        com_world=V.mean(axis=0),
        material="stone",
        marked_support=False,
        on_ground=False,
    )


def lifted(mesh: trimesh.Trimesh, corner: tuple[float, float, float], dz: float) -> trimesh.Trimesh:
    """The mesh with the vertex at ``corner`` moved up by ``dz``: its top quad twisted."""
    V = np.asarray(mesh.vertices, dtype=float).copy()
    k = int(np.argmin(np.linalg.norm(V - corner, axis=1)))
    V[k, 2] += dz
    return trimesh.Trimesh(V, mesh.faces, process=False)


def top(patches, normal=(0.0, 0.0, 1.0)) -> np.ndarray:
    return np.flatnonzero(patches.normals @ np.asarray(normal) > 0.99)


def test_a_box_has_six_patches_with_its_planes() -> None:
    p = element_patches(element(box((1.0, 0.6, 0.4), (3.0, -2.0, 0.2))), ContactConfig())
    assert len(p.groups) == 6
    assert sorted(np.round(p.areas, 9)) == sorted([0.6, 0.6, 0.4, 0.4, 0.24, 0.24])
    (k,) = top(p)
    np.testing.assert_allclose(p.centres[k], [3.0, -2.0, 0.4], atol=1e-12)
    np.testing.assert_allclose(np.cross(p.u[k], p.v[k]), p.normals[k], atol=1e-12)
    assert p.residuals.max() < 1e-12


def test_a_twisted_face_stays_one_patch_with_its_best_fit_plane() -> None:
    """One corner of the top lifted by 2 mm (a twisted quad, as exports give): still one
    patch, whose plane passes between the two triangles' planes."""
    mesh = lifted(box((0.5, 0.5, 0.3), (0, 0, 0.15)), (0.25, 0.25, 0.3), 2e-3)
    p = element_patches(element(mesh), ContactConfig())
    assert len(p.groups) == 6
    (k,) = top(p)
    assert len(p.groups[k]) == 2
    assert 0 < p.residuals[k] < 1e-3  # the fit spreads the 2 mm over the four corners
    assert np.degrees(np.arccos(p.normals[k, 2])) < 0.2


def test_a_face_twisted_beyond_the_patch_distance_splits() -> None:
    mesh = lifted(box((0.5, 0.5, 0.3), (0, 0, 0.15)), (0.25, 0.25, 0.3), 2e-2)
    p = element_patches(element(mesh), ContactConfig())
    assert len(p.groups) == 7 and len(top(p)) == 2  # the top: two patches, a triangle each
    assert p.residuals.max() < 1e-9


def test_faces_at_a_kink_stay_two_patches() -> None:
    """A block whose top is a ridge, each half 3° from level: 6° between them, so across its
    30 cm each half lies 31 mm off the other's plane, far beyond the patch distance."""
    slope = np.tan(np.radians(3))
    V = np.array(
        [[x, y, 0.0] for x in (-0.3, 0.0, 0.3) for y in (-0.2, 0.2)]
        + [[x, y, 0.3 - abs(x) * slope] for x in (-0.3, 0.0, 0.3) for y in (-0.2, 0.2)]
    )
    p = element_patches(element(trimesh.convex.convex_hull(V)), ContactConfig())
    halves = top(p)
    assert len(p.groups) == 7 and len(halves) == 2
    between = np.degrees(np.arccos(p.normals[halves[0]] @ p.normals[halves[1]]))
    assert between == pytest.approx(6, abs=1e-6)


@settings(max_examples=25, deadline=None)
@given(
    q=st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1),
    t=st.lists(st.floats(-50, 50), min_size=3, max_size=3),
)
def test_patches_move_with_the_element(q: list[float], t: list[float]) -> None:
    """Patches are a property of the shape: a rigid motion moves their planes with it, even
    50 m from the origin."""
    from planner.geometry import quat_to_matrix

    R = quat_to_matrix(np.asarray(q) / np.linalg.norm(q))
    mesh = lifted(box((0.7, 0.5, 0.3)), (0.35, 0.25, 0.15), 1e-3)
    ref = element_patches(element(mesh), ContactConfig())
    moved = mesh.copy()
    moved.vertices = np.asarray(mesh.vertices) @ R.T + np.asarray(t)
    p = element_patches(element(moved), ContactConfig())
    assert len(p.groups) == len(ref.groups) == 6
    order = [int(np.argmax(p.normals @ (R @ n))) for n in ref.normals]
    np.testing.assert_allclose(p.normals[order], ref.normals @ R.T, atol=1e-9)
    np.testing.assert_allclose(p.centres[order], ref.centres @ R.T + t, atol=1e-9)
    np.testing.assert_allclose(p.areas[order], ref.areas, rtol=1e-9)
