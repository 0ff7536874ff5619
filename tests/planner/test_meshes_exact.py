"""The planner's exact geometry for the path bounds: element meshes and depths
(planner.meshes), the spacing of checked states (planner.sampling) and the fleet a plan embeds
(planner.robots.serialize). The replay (planner.verify) has its own of each, tested apart."""

from __future__ import annotations

import itertools

import coal
import numpy as np
import pytest
import trimesh
from helpers import REPO

from planner import load_design
from planner.design import Design
from planner.meshes import ElementMeshes
from planner.robots import load_fleet
from planner.robots.serialize import fleet_from_dict, fleet_to_dict
from planner.sampling import densify, robot_points

WALL = REPO / "samples" / "wall-40.zip"


@pytest.fixture(scope="module")
def design() -> Design:
    return load_design(WALL)


def test_fleet_round_trips_through_the_plan(design: Design) -> None:
    fleet = load_fleet(design)
    other = load_design(REPO / "samples" / "arch-15.zip")  # refs resolved: any design will do
    back = fleet_from_dict(fleet_to_dict(fleet), other)
    for a, b in zip(fleet.robots, back.robots, strict=True):
        assert a.joint_names == b.joint_names
        np.testing.assert_allclose(a.lower, b.lower)
        np.testing.assert_allclose(a.upper, b.upper)
        q = (a.lower + a.upper) / 2
        np.testing.assert_allclose(a.shape_poses(q), b.shape_poses(q), atol=1e-12)
        np.testing.assert_allclose(a.tool_pose(q), b.tool_pose(q), atol=1e-12)


def test_neighbours_that_touch_are_not_colliding_and_overlaps_have_their_depth(
    design: Design,
) -> None:
    meshes = ElementMeshes(design)
    a, b = design.element("c00-b02"), design.element("c00-b03")  # side by side on the ground
    assert meshes.element_pair(a.id, a.T_world_element, b.id, b.T_world_element, 5e-3) is None
    for push in (0.004, 0.01, 0.03):
        T = a.T_world_element.copy()
        T[0, 3] += push  # into b, which stands at larger x
        depth = meshes.element_pair(a.id, T, b.id, b.T_world_element, 0.0)
        assert depth == pytest.approx(push, rel=0.05)


def test_a_capsule_sinking_into_a_block_reads_its_depth_continuously(design: Design) -> None:
    """The hook (a capsule) lowered onto a block's top face, tilted as on a sloping face: the
    signed distance is the axis's distance minus the radius, exact and continuous; coal's own
    answer for a primitive in a triangle mesh is one triangle's penetration, which jumps."""
    meshes = ElementMeshes(design)
    block = design.element("c00-b03")
    T_b = block.T_world_element
    top = float((block.vertices @ T_b[:3, :3].T + T_b[:3, 3])[:, 2].max())
    centre = T_b[:3, 3]
    radius, length = 0.12, 0.3
    geom = coal.Capsule(radius, length)
    tilt = 0.5  # rad about x: the lower cap meets the face first
    R = np.array([[1, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]])
    lowest = radius + length / 2 * np.cos(tilt)  # centre above the capsule's lowest point
    previous = None
    for depth in np.linspace(-0.02, 0.06, 33):  # < 0: above the face
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = [centre[0], centre[1], top + lowest - depth]
        d = meshes.shape_distance(geom, T, block.id, T_b)
        assert d == pytest.approx(-depth, abs=1e-6)
        if previous is not None:
            assert abs(d - previous) < 0.0026  # 2.5 mm steps: no jumps
        previous = d
        pen = meshes.shape_element(geom, T, block.id, T_b, 3e-3)
        assert (pen is None) if depth <= 3e-3 else pen == pytest.approx(depth, abs=1e-6)


def test_the_inside_of_an_element_is_told_from_its_outside_at_faces_edges_and_corners(
    design: Design,
) -> None:
    """A sphere's sign against the mesh agrees with trimesh's point containment at random
    points around blocks, and at points straight out of each corner and edge (where one
    face's normal gives the wrong side and the pseudo-normal the right one)."""
    meshes = ElementMeshes(design)
    rng = np.random.default_rng(3)
    probe = coal.Sphere(1e-4)
    for eid in ("c00-b03", "c01-b00", "c02-b02"):
        e = design.element(eid)
        mesh = trimesh.Trimesh(e.vertices, e.faces)
        lo, hi = e.vertices.min(axis=0), e.vertices.max(axis=0)
        mid = (lo + hi) / 2
        corners = np.array(
            [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        )
        edges = np.array(
            [(a + b) / 2 for a, b in itertools.combinations(corners, 2) if np.sum(a != b) == 1]
        )
        near = np.concatenate([corners, edges])
        out = near + 0.01 * (near - mid) / np.linalg.norm(near - mid, axis=1)[:, None]
        inn = near - 0.01 * (near - mid) / np.linalg.norm(near - mid, axis=1)[:, None]
        P = np.concatenate([rng.uniform(lo - 0.05, hi + 0.05, size=(60, 3)), out, inn])
        inside = mesh.contains(P)
        for p, expected in zip(P, inside, strict=True):
            T = np.eye(4)
            T[:3, 3] = p
            d = meshes.shape_distance(probe, T, eid, np.eye(4))
            assert (d < 0) == bool(expected), (eid, p, d)


def test_densify_bounds_the_motion_between_checked_states(design: Design) -> None:
    fleet = load_fleet(design)
    q0 = {r.name: r.home for r in fleet.robots}
    q1 = {r.name: r.home + 0.3 * (r.upper - r.home) for r in fleet.robots}
    t = np.array([0.0, 1.0])
    q = {a: np.stack([q0[a], q1[a]]) for a in q0}
    points = robot_points(fleet)
    td, qd = densify(t, q, lambda _t, s: points(s), 0.05)
    P = np.stack([points({a: qd[a][i] for a in qd}) for i in range(len(td))])
    step = np.linalg.norm(np.diff(P, axis=0), axis=2).max()
    assert step <= 0.05 + 1e-9
    assert td[0] == 0.0 and td[-1] == 1.0
