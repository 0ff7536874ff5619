"""Infeasible subgoals are answered with a reason that names the element, and never raise."""

from __future__ import annotations

import dataclasses

import pytest

from planner.bounds import BoundStatus, pose_bound, seq_bound
from planner.config import PlannerConfig, RestartConfig
from planner.deadline import CancelToken, Deadline
from planner.problem import make_problem
from planner.robots import default_fleet_spec, parse_fleet, resolve_fleet

QUICK = PlannerConfig(pose=RestartConfig(t_max=1.0), seq=RestartConfig(t_max=1.0))


def test_an_element_out_of_reach_is_infeasible_and_named(stack) -> None:
    doc = default_fleet_spec().model_dump(mode="json")
    mobile = next(r for r in doc["robots"] if r["role"] == "mobile")
    # The mobile robot's base stays at x <= -3, so its gripper ends before x = -0.1: the block
    # at x 1.2 … 2.0 is out of its reach (and no NLP is needed to know it).
    mobile["joints"][0]["limits"] = {"lower": -6.0, "upper": -3.0}
    fleet = resolve_fleet(parse_fleet(doc), stack)
    problem = make_problem(stack, ["b2"], ["b0", "b1"], fleet=fleet)
    for bound in (pose_bound, seq_bound):
        r = bound(problem, QUICK, Deadline.never())
        assert r.status is BoundStatus.INFEASIBLE
        assert "element 'b2'" in r.reason and "out of reach" in r.reason
        assert r.failure is not None and r.failure.element == "b2"
        assert r.attempts == 0  # decided before any NLP


@pytest.mark.slow  # every bound on the hut: 4 s
def test_an_enclosed_target_is_infeasible_and_named(hut) -> None:
    walls = ["wall_n", "wall_s", "wall_e", "wall_w", "roof"]
    problem = make_problem(hut, ["inner"], walls)
    r = pose_bound(problem, QUICK, Deadline.never())
    assert r.status is BoundStatus.INFEASIBLE, r.reason
    assert "element 'inner'" in r.reason and "t_max" in r.reason
    assert r.attempts >= 2 and r.restarts == r.attempts - 1
    assert r.failure is not None and r.failure.element == "inner"
    s = seq_bound(problem, QUICK, Deadline.never())
    assert s.status is BoundStatus.INFEASIBLE and "element 'inner'" in s.reason


def test_with_an_opening_the_same_element_is_placed(hut) -> None:
    """Control: without the roof and the east wall the hut is open, and the block is placed."""
    problem = make_problem(hut, ["inner"], ["wall_n", "wall_s", "wall_w"])
    cfg = dataclasses.replace(QUICK, pose=RestartConfig(t_max=5.0), seq=RestartConfig(t_max=5.0))
    r = seq_bound(problem, cfg, Deadline.never())
    assert r.feasible, r.reason


def test_a_cancelled_token_is_a_timeout(stack) -> None:
    token = CancelToken()
    token.cancel()
    problem = make_problem(stack, ["b0"])
    r = pose_bound(problem, QUICK, Deadline.never(token))
    assert r.status is BoundStatus.TIMEOUT and r.reason


def test_a_start_in_collision_is_reported(stack) -> None:
    problem = make_problem(stack, ["t0"], ["b0", "b1", "b2"])
    start = {k: v.copy() for k, v in problem.start.items()}
    start["crane"][:3] = [0.0, 0.0, 0.3]  # the hook inside block b0
    problem = make_problem(
        stack, ["t0"], ["b0", "b1", "b2"], workspace=problem.workspace, start=start
    )
    r = seq_bound(problem, QUICK, Deadline.never())
    assert r.status is BoundStatus.INFEASIBLE and "start configuration" in r.reason
    assert "'t0'" in r.reason and r.failure is not None and r.failure.collisions
