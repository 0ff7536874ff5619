"""The crane's lift-over and the mobile robot's back-off (planner.bounds.detour), checked on
the default fleet of the wall-40 sample: heights and distances measured with the robots' own
forward kinematics, and a real phase solved by it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from helpers import REPO

from planner import load_design
from planner.bounds.detour import BACK_OFF, CLEARANCE, detour_vertices, lift_joint
from planner.meshes import shape_box_corners
from planner.robots import load_fleet


@pytest.fixture(scope="module")
def fleet():
    return load_fleet(load_design(REPO / "samples" / "wall-40.zip"))


def test_only_the_crane_has_a_hoist(fleet) -> None:
    crane, mobile = fleet.crane, fleet.mobile
    iz = lift_joint(crane)
    assert iz is not None and crane.joint_names[iz] == "z"
    assert lift_joint(mobile) is None  # its lift rises after the base turns


def test_the_hook_and_its_load_clear_the_structure_under_the_way(fleet) -> None:
    crane, mobile = fleet.crane, fleet.mobile
    iz = lift_joint(crane)
    assert iz is not None
    q0, q1 = crane.home.copy(), crane.home.copy()
    q0[:3] = [0.0, 0.0, 1.0]
    q1[:3] = [6.0, 0.0, 0.8]
    wall = np.array([[[2.5, -1.0, 0.0], [3.5, 1.0, 2.0]]])  # 2 m high, half-way along
    T = crane.tool_pose(q0)
    load = T[:3, 3] + np.array(
        [[x, y, z] for x in (-0.2, 0.2) for y in (-0.2, 0.2) for z in (-0.5, 0.0)]
    )
    q = {crane.name: q0, mobile.name: mobile.home}
    qe = {crane.name: q1, mobile.name: mobile.home}
    V = detour_vertices(fleet, q, qe, (crane.name,), {crane.name: load}, wall)
    assert V is not None
    up, across = V[crane.name][1], V[crane.name][2]
    lowest = crane.tool_pose(up)[2, 3] - 0.5  # the load hangs 0.5 m below the hook
    assert lowest == pytest.approx(2.0 + CLEARANCE)
    np.testing.assert_allclose(up[:2], q0[:2])
    np.testing.assert_allclose(across[:2], q1[:2])
    assert across[iz] == up[iz]
    np.testing.assert_allclose(V[mobile.name], np.repeat(mobile.home[None], 4, axis=0))
    # Nothing under the way, or both ends already above it: the straight line serves.
    assert detour_vertices(fleet, q, qe, (crane.name,), {}, np.zeros((0, 2, 3))) is None
    low = np.array([[[2.5, -1.0, 0.0], [3.5, 1.0, 0.2]]])
    assert detour_vertices(fleet, q, qe, (crane.name,), {}, low) is None


def test_a_mobile_robot_with_empty_hands_backs_away_from_its_tool(fleet) -> None:
    crane, mobile = fleet.crane, fleet.mobile
    ix, iy = mobile.base_joints()
    q0 = mobile.home.copy()
    q1 = mobile.home.copy()
    q1[ix] += 3.0
    q = {crane.name: crane.home, mobile.name: q0}
    qe = {crane.name: crane.home, mobile.name: q1}
    V = detour_vertices(fleet, q, qe, (mobile.name,), {}, np.zeros((0, 2, 3)))
    assert V is not None
    path = V[mobile.name]
    assert len(path) == 6 and len(V[crane.name]) == 6
    np.testing.assert_allclose(path[[0, -1]], [q0, q1])
    for k, end in ((1, q0), (-2, q1)):
        tool = mobile.tool_pose(end)[:2, 3]
        before = np.linalg.norm(end[[ix, iy]] - tool)
        after = np.linalg.norm(path[k][[ix, iy]] - tool)
        assert after == pytest.approx(before + BACK_OFF)
        np.testing.assert_allclose(path[k][2:], end[2:])  # backs off first, then folds
    # Between, it drives folded in its travel posture (the robot file's), backed off.
    folded = np.isfinite(mobile.travel)
    assert folded.any() and not folded[[ix, iy]].any()
    for k, back in ((2, 1), (3, -2)):
        np.testing.assert_allclose(path[k][folded], mobile.travel[folded])
        np.testing.assert_allclose(path[k][[ix, iy]], path[back][[ix, iy]])
    # Folded, it is low and compact: nothing above 2.4 m, or farther than 1 m from its base.
    bodies = mobile.kinematics.body_poses(path[2])
    pts = np.concatenate(
        [
            shape_box_corners(s) @ bodies[s.link][:3, :3].T + bodies[s.link][:3, 3]
            for s in mobile.shapes
            if s.name != "mast"
        ]
    )
    assert pts[:, 2].max() < 2.4
    assert np.linalg.norm(pts[:, :2] - path[2][[ix, iy]], axis=1).max() < 1.0
    # Without a travel posture it only backs off and comes back in.
    plain = replace(mobile, travel=None)
    V = detour_vertices(_with(fleet, plain), q, qe, (mobile.name,), {}, np.zeros((0, 2, 3)))
    assert V is not None and len(V[mobile.name]) == 4
    # Holding the element it drives as it is (the grasp must not be dragged).
    held = {mobile.name: np.zeros((8, 3))}
    assert detour_vertices(fleet, q, qe, (mobile.name,), held, np.zeros((0, 2, 3))) is None


def test_resampled_legs_keep_every_corner_as_a_waypoint(fleet) -> None:
    """Resampling a lift-over path by arc length would cut its corners (a chord from the
    hoist to the traverse dips back into what it lifted over); by legs, each vertex is kept."""
    from planner.bounds.full import joint_scale, resample_legs

    crane, mobile = fleet.crane, fleet.mobile
    q0 = crane.home.copy()
    q0[:3] = [0.0, 0.0, 1.0]
    up, across, q1 = q0.copy(), q0.copy(), q0.copy()
    up[2] = across[2] = 4.0
    across[0] = q1[0] = 10.0
    V = {
        crane.name: np.stack([q0, up, across, q1]),
        mobile.name: np.repeat(mobile.home[None], 4, 0),
    }
    Q = resample_legs(V, 10, joint_scale(fleet))
    path = Q[crane.name]
    assert len(path) == 11
    for vertex in (q0, up, across, q1):
        assert np.min(np.linalg.norm(path - vertex, axis=1)) < 1e-12
    # Between the corners the hook never dips below the traverse, nor strays off the legs.
    travel = path[(path[:, 0] > 1e-9) & (path[:, 0] < 10.0 - 1e-9)]
    assert len(travel) and np.allclose(travel[:, 2], 4.0)
    np.testing.assert_allclose(Q[mobile.name], np.repeat(mobile.home[None], 11, 0))


def _with(fleet, robot):
    """The fleet with one robot replaced."""
    return replace(fleet, robots=tuple(robot if r.name == robot.name else r for r in fleet.robots))


def test_a_lift_over_and_a_fold_in_one_phase_move_in_step(fleet) -> None:
    """Both agents detour (the handover: the crane lifts its load over a wall while the
    mobile robot folds and drives): each keeps every vertex of its own path, at the union of
    the fractions where either turns."""
    crane, mobile = fleet.crane, fleet.mobile
    ix, _ = mobile.base_joints()
    c0, c1 = crane.home.copy(), crane.home.copy()
    c0[:3], c1[:3] = [0.0, 0.0, 1.0], [6.0, 0.0, 0.8]
    m0, m1 = mobile.home.copy(), mobile.home.copy()
    m1[ix] += 3.0
    wall = np.array([[[2.5, -1.0, 0.0], [3.5, 1.0, 2.0]]])
    q, qe = {crane.name: c0, mobile.name: m0}, {crane.name: c1, mobile.name: m1}
    V = detour_vertices(fleet, q, qe, (crane.name, mobile.name), {}, wall)
    assert V is not None
    alone_c = detour_vertices(fleet, q, qe, (crane.name,), {}, wall)
    alone_m = detour_vertices(fleet, q, qe, (mobile.name,), {}, np.zeros((0, 2, 3)))
    assert alone_c is not None and alone_m is not None
    assert len(V[crane.name]) == len(V[mobile.name]) > 6
    for name, alone in ((crane.name, alone_c), (mobile.name, alone_m)):
        for vertex in alone[name]:
            assert np.min(np.linalg.norm(V[name] - vertex, axis=1)) < 1e-12


def test_a_folded_mobile_robot_drives_round_what_stands_low(fleet) -> None:
    """A wall on the floor between its base's start and goal: folded, the robot passes
    round its end, its heading turning with the distance driven; walls higher up than the
    folded robot are passed under (their outline at its height is empty)."""
    from planner.bounds.detour import ROUTE_CLEARANCE, travel_extent

    crane, mobile = fleet.crane, fleet.mobile
    ix, iy = mobile.base_joints()
    it = mobile.joint_names.index("theta")
    q0, q1 = mobile.home.copy(), mobile.home.copy()
    q0[[ix, iy]], q1[[ix, iy]] = [0.0, 0.0], [6.0, 0.0]
    q1[it] = q0[it] + 1.0
    wall = np.array([[3.0, -2.0], [3.4, -2.0], [3.4, 2.0], [3.0, 2.0]])
    asked: list[float] = []

    def outlines(below: float) -> list[np.ndarray]:
        asked.append(below)
        return [wall]

    q, qe = {crane.name: crane.home, mobile.name: q0}, {crane.name: crane.home, mobile.name: q1}
    V = detour_vertices(fleet, q, qe, (mobile.name,), {}, np.zeros((0, 2, 3)), outlines)
    assert V is not None
    path = V[mobile.name]
    top, radius = travel_extent(mobile, path[2])
    assert asked == [pytest.approx(top + ROUTE_CLEARANCE)]
    assert len(path) > 6
    drive = path[2:-2]  # folded, from the back-off at the start to the one at the end
    folded = np.isfinite(mobile.travel)
    np.testing.assert_allclose(
        drive[:, folded], np.repeat(mobile.travel[None, folded], len(drive), 0)
    )
    xy = drive[:, [ix, iy]]
    assert np.abs(xy[:, 1]).max() > 2.0 + radius  # round an end of the wall
    assert np.all(np.diff(drive[:, it]) * np.sign(q1[it] - q0[it]) >= -1e-12)
