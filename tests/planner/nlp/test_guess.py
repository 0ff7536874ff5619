"""The construction NLP's initial guess (planner.nlp.guess): turning the mobile robot's base to
face what it is to place, within its yaw limits."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from helpers import box, obj_bytes

import planner
from planner.nlp.guess import face_towards
from planner.robots import load_fleet
from planner.robots.fleet import Robot


@pytest.fixture(scope="module")
def mobile(tmp_path_factory: pytest.TempPathFactory) -> Robot:
    root = tmp_path_factory.mktemp("one")
    (root / "meshes").mkdir()
    (root / "meshes" / "a.obj").write_bytes(obj_bytes(box((0.6, 0.6, 0.4), (0.0, 0.0, 0.2))))
    doc = {
        "format": "montage.design/1",
        "name": "one",
        "elements": [{"id": "a", "mesh": "meshes/a.obj", "support": True}],
        "site": {"ground_z": 0.0, "stock_area": {"center": [6.0, 0.0, 0.0], "size": [2.0, 2.0]}},
    }
    (root / "design.json").write_text(json.dumps(doc))
    return load_fleet(planner.load_design(root)).mobile


def _heading(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ix, iy = robot.base_joints() or (0, 1)
    centre = robot.kinematics.body_poses(q)[max(ix, iy) + 1][:2, 3]
    return centre, robot.tool_pose(q)[:2, 3] - centre


def test_the_base_turns_to_face_the_target_within_its_limits(mobile: Robot) -> None:
    base = mobile.base_joints() or (0, 1)
    yaw = 2  # x, y, theta, lift, shoulder, wrist in the default fleet
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = rng.uniform(mobile.lower, mobile.upper)
        q[4] = rng.uniform(-0.5, 0.5)  # the arm reaching out, not folded over the base
        if rng.random() < 0.5:
            q[yaw] = mobile.upper[yaw] - rng.uniform(0.0, 0.3)  # wound up next to its limit
        target = q[list(base)] + rng.uniform(-4.0, 4.0, 2)
        out = face_towards(mobile, q, target, base)
        assert mobile.lower[yaw] <= out[yaw] <= mobile.upper[yaw]
        np.testing.assert_array_equal(np.delete(out, yaw), np.delete(q, yaw))
        centre, arm = _heading(mobile, out)
        want = target - centre
        cos = float(arm @ want / (np.linalg.norm(arm) * np.linalg.norm(want)))
        assert cos > 1 - 1e-9
        # the smallest turn, or 2π less when that would pass a limit
        turn = abs(out[yaw] - q[yaw])
        assert turn <= math.pi + 1e-9 or abs(turn - 2 * math.pi) <= math.pi + 1e-9


def test_a_target_behind_turns_the_base_half_round_and_one_on_its_axis_not_at_all(
    mobile: Robot,
) -> None:
    base = mobile.base_joints() or (0, 1)
    q = mobile.home.copy()
    centre, arm = _heading(mobile, q)
    behind = face_towards(mobile, q, centre - 3.0 * arm / np.linalg.norm(arm), base)
    assert abs(abs(behind[2] - q[2]) - math.pi) < 1e-6
    np.testing.assert_array_equal(face_towards(mobile, q, centre, base), q)
