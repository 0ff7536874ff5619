"""P_full (planner.bounds.full): the time law, the phases of a skeleton, and the phase NLP on a
real design (the wall-40 sample), its answer checked independently."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from helpers import REPO

from planner import load_design
from planner.bounds import BoundStatus, seq_bound
from planner.bounds.full import (
    PathCache,
    PathProblem,
    full_bound,
    joint_scale,
    rest_profile,
    solve_full,
    straight_path,
)
from planner.config import FullConfig, PlannerConfig
from planner.deadline import Deadline
from planner.design import Design
from planner.problem import BoundProblem, make_problem

WALL = REPO / "samples" / "wall-40.zip"


@pytest.fixture(scope="module")
def design() -> Design:
    return load_design(WALL)


@pytest.fixture(scope="module")
def second(design: Design) -> PathProblem:
    """The second block of the wall, beside the first: the mobile robot works next to it."""
    config = PlannerConfig()
    first = make_problem(design, ["c00-b03"], [])
    seq = seq_bound(first, config, Deadline.never())
    assert seq.feasible, seq.reason
    start = seq.final_configuration()
    assert start is not None
    problem = make_problem(design, ["c00-b02"], ["c00-b03"], workspace=first.workspace, start=start)
    seq = seq_bound(problem, config, Deadline.never())
    assert seq.feasible, seq.reason
    return PathProblem(problem, seq)


@pytest.mark.parametrize("n", [1, 2, 5, 10, 16])
def test_the_rest_to_rest_law_is_monotone_and_symmetric(n: int) -> None:
    s = rest_profile(n)
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0)
    assert np.all(np.diff(s) > 0)
    np.testing.assert_allclose(s + s[::-1], 1.0, atol=1e-12)
    if n >= 4:  # it starts and ends slowly
        assert s[1] - s[0] < s[n // 2 + 1] - s[n // 2]


def test_phases_follow_the_skeleton_and_its_modes(second: PathProblem) -> None:
    phases = second.phases
    assert [p.action for p in phases] == ["pick", "liftUp", "handover", "place"]
    assert [p.moving for p in phases] == [("crane",), ("crane",), ("crane", "mobile"), ("mobile",)]
    assert [p.holder for p in phases] == [None, "crane", "crane", "mobile"]
    assert phases[0].T_static is not None  # waiting at the stock
    assert phases[1].placed == frozenset({"c00-b03"})
    q = second.seq.configurations
    assert q is not None
    for k, p in enumerate(phases):
        for a in p.q0:
            np.testing.assert_array_equal(p.q0[a], q[a][k])
            np.testing.assert_array_equal(p.q1[a], q[a][k + 1])
    # The element is where its holder's grasp puts it at both ends of every held phase.
    fleet = second.bound.fleet
    for before, after in itertools.pairwise(phases):
        np.testing.assert_allclose(
            before.element_pose(before.q1, fleet), after.element_pose(after.q0, fleet), atol=1e-6
        )


def test_joint_scales_measure_radial_reach(second: PathProblem) -> None:
    fleet = second.bound.fleet
    scale = joint_scale(fleet)
    crane, mobile = fleet.crane, fleet.mobile
    for r in (crane, mobile):
        prismatic = np.array(r.joint_kinds) == "prismatic"
        assert np.all(scale[r.name][prismatic] == 1.0)
    # The mobile robot's base turns its 2.4 m arm; the crane's yaw turns the hook about itself.
    assert scale[mobile.name][mobile.joint_names.index("theta")] > 2.4
    assert scale[crane.name][crane.joint_names.index("yaw")] == pytest.approx(1.0, abs=0.2)


def test_where_the_straight_line_collides_the_nlp_finds_a_path(second: PathProblem) -> None:
    """A phase whose straight line the exact check rejects is solved by the phase NLP, and
    its path passes the exact check on its own."""
    config = PlannerConfig()
    cache: PathCache = second.cache
    checker = cache.checker(second.bound)
    opt = config.paths.full
    blocked = []
    for p in second.phases:
        second.bound.scene.sync(p.placed)
        hits, _ = checker.check(
            p, np.linspace(0, 1, opt.steps + 1), straight_path(p, opt.steps), 0.02
        )
        if hits:
            blocked.append(p)
    assert blocked, "the straight lines of this subgoal were expected to collide somewhere"
    phase = min(blocked, key=lambda p: len(p.moving))  # the smallest NLP to build
    sol = solve_full(second, config, Deadline.never(), only=[phase.k])
    (path,) = sol.paths
    assert path.status is BoundStatus.FEASIBLE, path.reason
    assert path.method == "nlp" and path.solves >= 1 and path.iterations > 0
    assert path.q is not None
    fleet = second.bound.fleet
    for agent, q in path.q.items():
        assert q.shape == (opt.steps + 1, fleet.robot(agent).n_dof)
        np.testing.assert_allclose(q[0], phase.q0[agent], atol=1e-9)
        np.testing.assert_allclose(q[-1], phase.q1[agent], atol=1e-9)
        r = fleet.robot(agent)
        assert np.all(q >= r.lower - 1e-6) and np.all(q <= r.upper + 1e-6)
        if agent not in phase.moving:
            np.testing.assert_allclose(q, np.repeat(q[:1], len(q), 0))
    second.bound.scene.sync(phase.placed)
    hits, states = checker.check(phase, np.linspace(0, 1, opt.steps + 1), path.q, 0.01)
    assert not hits and states > 0
    line = straight_path(phase, opt.steps)
    assert max(np.abs(path.q[a] - line[a]).max() for a in phase.moving) > 1e-3


def test_full_bound_answers_with_the_whole_path(design: Design) -> None:
    """The first block: P_full answers with the whole path, through P_seq's switches."""
    config = PlannerConfig()
    problem: BoundProblem = make_problem(design, ["c00-b03"], [])
    seq = seq_bound(problem, config, Deadline.never())
    result = full_bound(PathProblem(problem, seq), config, Deadline.never())
    assert result.feasible, result.reason
    assert result.bound == "full"
    opt = FullConfig()
    assert result.configurations is not None
    for agent, q in result.configurations.items():
        assert q.shape == (4 * opt.steps + 1, problem.fleet.robot(agent).n_dof)
        assert seq.configurations is not None
        np.testing.assert_allclose(q[:: opt.steps], seq.configurations[agent], atol=1e-9)
    assert len(result.waypoints) == 4 * opt.steps + 1
    assert result.grasps == seq.grasps


def test_full_bound_stops_at_a_passed_deadline(second: PathProblem) -> None:
    result = full_bound(second, PlannerConfig(), Deadline.after(-1.0))
    assert result.status is BoundStatus.TIMEOUT
    assert "deadline" in result.reason


def test_a_tool_that_cuts_into_the_element_before_touching_it_collides(
    second: PathProblem,
) -> None:
    """The handover's touch exempts the mobile robot's gripper only as deep as it rests on the
    element at the end: a path that drives the gripper 6 cm into the element and back out
    onto the face it takes it by is a collision, though the run of hits reaches the end."""
    fleet = second.bound.fleet
    mobile = fleet.mobile
    phase = second.phases[2]
    assert phase.action == "handover"
    q1 = phase.q1[mobile.name]
    T_tool = mobile.tool_pose(q1)
    T_e = phase.element_pose(phase.q1, fleet)
    inward = T_e[:3, 3] - T_tool[:3, 3]
    inward[2] = 0.0
    inward /= np.linalg.norm(inward)
    q_in = q1.copy()
    q_in[list(mobile.joint_names).index("x")] += 0.06 * inward[0]
    q_in[list(mobile.joint_names).index("y")] += 0.06 * inward[1]
    path = {a: np.stack([phase.q1[a], phase.q1[a], phase.q1[a]]) for a in phase.q1}
    path[mobile.name][1] = q_in
    checker = second.cache.checker(second.bound)
    second.bound.scene.sync(phase.placed)
    hits, _ = checker.check(phase, np.array([0.0, 0.5, 1.0]), path, 0.01)
    pair = (f"{mobile.name}/gripper", f"held:{phase.element}")
    deep = [h for h in hits if pair in h.pairs]
    assert deep and max(h.pairs[pair] for h in deep) > 0.03
    # Resting on the face the whole way (the path standing still at its end) is no collision.
    still = {a: np.stack([phase.q1[a]] * 3) for a in phase.q1}
    hits, _ = checker.check(phase, np.array([0.0, 0.5, 1.0]), still, 0.01)
    assert not [h for h in hits if pair in h.pairs]


def test_a_sampler_state_with_the_tool_through_what_it_takes_is_invalid(
    second: PathProblem,
) -> None:
    """P_RRT's validity (``PathChecker.valid``) exempts a tool's contact at the phase's end
    only as deep as the exact check does: a gripper 6 cm inside the element it takes at the
    handover is invalid (RRT-Connect once returned paths 24 cm through it), 2 mm is not."""
    fleet = second.bound.fleet
    mobile = fleet.mobile
    phase = second.phases[2]
    q1 = phase.q1[mobile.name]
    T_e = phase.element_pose(phase.q1, fleet)
    inward = T_e[:3, 3] - mobile.tool_pose(q1)[:3, 3]
    inward[2] = 0.0
    inward /= np.linalg.norm(inward)
    checker = second.cache.checker(second.bound)
    second.bound.scene.sync(phase.placed)

    def pushed(depth: float) -> dict[str, np.ndarray]:
        q = dict(phase.q1)
        q[mobile.name] = q1.copy()
        q[mobile.name][list(mobile.joint_names).index("x")] += depth * inward[0]
        q[mobile.name][list(mobile.joint_names).index("y")] += depth * inward[1]
        return q

    assert checker.valid(phase, phase.q1)
    assert checker.valid(phase, pushed(0.002))
    assert not checker.valid(phase, pushed(0.06))
