"""The crane's lift-over and the mobile robot's back-off (planner.bounds.detour), checked on
the default fleet of the wall-40 sample: heights and distances measured with the robots' own
forward kinematics, and a real phase solved by it."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import REPO

from planner import load_design
from planner.bounds.detour import BACK_OFF, CLEARANCE, detour_vertices, lift_joint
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
    for k, end in ((1, q0), (2, q1)):
        tool = mobile.tool_pose(end)[:2, 3]
        before = np.linalg.norm(end[[ix, iy]] - tool)
        after = np.linalg.norm(V[mobile.name][k][[ix, iy]] - tool)
        assert after == pytest.approx(before + BACK_OFF)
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
