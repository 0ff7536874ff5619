"""The paths of §IV-F on a real design: the first blocks of the wall-40 sample, planned by the
real bounds (P_seq, P_full, the RRT fallback when needed), turned into plan steps and replayed
by planner.verify with zero violations."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import REPO

from planner import load_design
from planner.bounds import BoundStatus, seq_bound
from planner.config import PlannerConfig
from planner.deadline import Deadline
from planner.design import Design
from planner.paths import SubgoalPaths, make_plan, plan_paths, to_plan_steps
from planner.plan import Plan
from planner.problem import make_problem
from planner.timing import limits_of, stretch_needed, time_path
from planner.verify import verify_plan

WALL = REPO / "samples" / "wall-40.zip"
#: The first course, growing from the block nearest the stock area along the contacts.
ORDER = ("c00-b03", "c00-b02", "c00-b01")


@pytest.fixture(scope="module")
def design() -> Design:
    return load_design(WALL)


@pytest.fixture(scope="module")
def subgoals(design: Design) -> list[SubgoalPaths]:
    """One subgoal per block, each starting where the previous one ended."""
    config = PlannerConfig()
    problem = make_problem(design, [ORDER[0]], [])
    start = problem.fleet.home()
    out = []
    for i, eid in enumerate(ORDER):
        problem = make_problem(design, [eid], ORDER[:i], workspace=problem.workspace, start=start)
        seq = seq_bound(problem, config, Deadline.never())
        assert seq.feasible, seq.reason
        paths = plan_paths(problem, seq, config, Deadline.never())
        assert paths.feasible, paths.reason
        out.append(paths)
        start = paths.final_configuration()
    return out


@pytest.fixture(scope="module")
def plan(subgoals: list[SubgoalPaths], design: Design) -> Plan:
    steps = []
    for i, sg in enumerate(subgoals):
        steps += to_plan_steps(
            sg, subgoal=i, first_order=len(steps), extra_timings=[sg.problem.seq]
        )
    return make_plan(design, subgoals[0].problem.bound.fleet, steps, status="partial")


@pytest.mark.slow  # a plan with paths and its replay: 17 s
def test_every_block_gets_a_path_and_the_plan_replays_without_violations(
    plan: Plan, design: Design
) -> None:
    assert [s.element for s in plan.steps] == list(ORDER)
    report = verify_plan(Plan.from_json(plan.to_json()), design)
    assert report.ok, report.summary()
    assert report.steps == len(ORDER)


def test_each_subgoal_records_its_branch_times_and_restarts(
    subgoals: list[SubgoalPaths],
) -> None:
    for sg in subgoals:
        assert sg.branch in ("full", "rrt")
        assert sg.records[0].bound == "full"
        assert all(r.wall_time > 0 for r in sg.records)
        if sg.branch == "full":
            assert [r.bound for r in sg.records] == ["full"]
            assert sg.records[0].status is BoundStatus.FEASIBLE
        else:
            assert sg.records[0].status is not BoundStatus.FEASIBLE
            assert [r.bound for r in sg.records][:2] == ["full", "rrt"]
        assert sg.seq_restarts == sg.problem.seq.restarts
        assert {p.method for p in sg.phases} <= {"line", "detour", "nlp", "smooth", "rrt"}
    # The first block's phases are mostly straight lines (one may need the NLP: postLift rises
    # above the stock area first).
    assert [p.method for p in subgoals[0].phases].count("line") >= 3
    # Its neighbours need the NLP somewhere (the mobile robot works beside placed blocks).
    assert any(p.method != "line" for sg in subgoals[1:] for p in sg.phases)


def test_paths_join_the_switching_configurations_of_p_seq(subgoals: list[SubgoalPaths]) -> None:
    for sg in subgoals:
        switches = sg.problem.seq.configurations
        assert switches is not None
        for k, p in enumerate(sg.phases):
            assert p.path.q is not None
            for agent, q in p.path.q.items():
                np.testing.assert_allclose(q[0], switches[agent][k], atol=1e-9)
                np.testing.assert_allclose(q[-1], switches[agent][k + 1], atol=1e-9)
            assert np.all(np.diff(p.t) > 0)
        # Each phase's clock is planner.timing's, the holder carrying the element.
        fleet = sg.problem.bound.fleet
        for p in sg.phases:
            assert p.path.q is not None
            holder = p.path.phase.holder
            mass = sg.problem.bound.design.element(p.path.phase.element).mass
            t = time_path(p.path.q, fleet, {holder: mass} if holder else {})
            np.testing.assert_allclose(p.t - p.t[0], t)
            # Its samples' finite differences are within the limits, the load's included.
            agents = [r.name for r in fleet.robots]
            v, a = limits_of(fleet, agents, {holder: mass} if holder else {})
            Q = np.concatenate([p.path.q[x] for x in agents], axis=1)
            assert stretch_needed(p.t, Q, v, a) <= 1 + 1e-6


def test_plan_steps_carry_both_agents_in_their_joint_order(
    plan: Plan, subgoals: list[SubgoalPaths]
) -> None:
    fleet = subgoals[0].problem.bound.fleet
    for step in plan.steps:
        agents = {tr.agent: tr for tr in step.trajectories}
        assert set(agents) == {r.name for r in fleet.robots}
        for r in fleet.robots:
            q = np.asarray(agents[r.name].q)
            assert q.shape[1] == r.n_dof
            assert np.all(q >= r.lower - 1e-6) and np.all(q <= r.upper + 1e-6)
        assert [a.action for a in step.actions] == ["pick", "liftUp", "handover", "place"]
        crane, mobile = step.holding
        assert crane.t_end == mobile.t_start  # the handover: no instant without a holder
        assert step.timings and step.timings[0].bound == "seq"
        assert {t.bound for t in step.timings} >= {"seq", "full"}
    assert plan.summary.parts_placed == len(ORDER)
    assert plan.summary.rrt_percent == pytest.approx(
        100 * sum(sg.branch == "rrt" for sg in subgoals) / len(subgoals)
    )


def test_the_search_interface_is_served(subgoals: list[SubgoalPaths]) -> None:
    """planner.search and planner.steps call the path planner through these."""
    sg = subgoals[1]
    assert sg.status is BoundStatus.FEASIBLE and sg.reason == ""
    trajectories = sg.step_trajectories(0)
    assert {t.agent for t in trajectories} == set(sg.problem.bound.start)
    end = sg.final_configuration()
    for t in trajectories:
        np.testing.assert_allclose(t.q[-1], end[t.agent])
    assert set(sg.rrt_steps) <= {0}
