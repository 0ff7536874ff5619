"""One subgoal of the search (planner.search) with real P_stab, P_pose and P_seq on the tower
of tests/planner/conftest.py, and the demotion of candidates whose motions failed
(planner.horizon.demoted)."""

from __future__ import annotations

import pytest

from planner import Design
from planner.bounds.base import BoundStatus
from planner.config import PlannerConfig, SearchConfig
from planner.deadline import Deadline
from planner.horizon import DEMOTE_SUBGOALS, demoted
from planner.logic import domain_of
from planner.plan import BoundTiming, PlanStep
from planner.problem import make_problem
from planner.search import SearchContext, solve_subgoal


def _first_tried(design: Design, demote: frozenset[str]) -> tuple[str, ...]:
    problem = make_problem(design, ())
    ctx = SearchContext(design, domain_of(design), problem.workspace, None)
    result = solve_subgoal(
        ctx,
        frozenset(),
        frozenset(),
        problem.workspace.fleet.home(),
        1,
        PlannerConfig(),
        Deadline.after(60),
        demoted=demote,
    )
    assert result.feasible, result.reason
    pose = [c for c in result.calls if c.bound == "pose"]
    return pose[0].order


def test_a_demoted_candidate_is_tried_after_the_others(tower: Design) -> None:
    """On the empty site both ground blocks pass P_stab; the one P_stab ranks first is tried
    first, unless it is demoted, when the other one goes first."""
    best = _first_tried(tower, frozenset())
    assert len(best) == 1 and best[0] in ("a", "d")
    assert _first_tried(tower, frozenset(best)) != best


def _step(subgoal: int, *timings: BoundTiming) -> PlanStep:
    return PlanStep(order=subgoal, subgoal=subgoal, element=f"e{subgoal}", timings=list(timings))


def test_demoted_are_the_candidates_a_geometric_bound_failed_on_lately() -> None:
    fail = BoundTiming(bound="full", seconds=1.0, outcome="infeasible", candidate=["x"])
    rrt = BoundTiming(bound="rrt", seconds=1.0, outcome="timeout", candidate=["y"])
    pose = BoundTiming(bound="pose", seconds=2.0, outcome="infeasible", candidate=["z"])
    seq = BoundTiming(bound="seq", seconds=2.0, outcome="infeasible", candidate=["w"])
    ok = BoundTiming(bound="full", seconds=1.0, outcome="feasible", candidate=["e3"])
    steps = [_step(0, fail), _step(1, rrt, pose), _step(2, seq), _step(3, ok)]
    # Failed motions, grasps and poses count (each bound spent its budget), recent ones only.
    assert demoted(steps, 4) == {"x", "y", "z", "w"}
    assert demoted(steps, 1 + DEMOTE_SUBGOALS) == {"y", "z", "w"}
    assert demoted(steps, 2 + DEMOTE_SUBGOALS) == {"w"}
    assert demoted(steps, 3 + DEMOTE_SUBGOALS) == set()
    assert demoted([], 0) == set()


def test_p_stab_demotes_nothing() -> None:
    """P_stab's verdict is milliseconds and changes with every part placed."""
    t = BoundTiming(bound="stab", seconds=0.01, outcome="infeasible", candidate=["x"])
    assert demoted([_step(0, t)], 1) == set()


@pytest.mark.slow  # P_seq solved again, with paths: 7 s
def test_a_part_whose_handover_admits_no_path_gets_another_p_seq_solution(tower: Design) -> None:
    """The real path planner behind a gate that turns down the first P_seq solution it is
    given for each order (as if its handover had no collision-free path): the search solves
    P_seq again from a sampled mobile base — another solution, not the hinted one again —
    plans its paths and places the part, the restart on the record; with no path restarts
    every candidate order fails at the gate."""
    from dataclasses import replace

    import numpy as np

    from planner.paths import plan_paths

    problem = make_problem(tower, ())
    ctx = SearchContext(tower, domain_of(tower), problem.workspace, None)
    seen: dict[tuple[str, ...], list[object]] = {}

    def gated(prob, seq, cfg, deadline):  # type: ignore[no-untyped-def]
        given = seen.setdefault(prob.skeleton.elements, [])
        given.append(seq)
        out = plan_paths(prob, seq, cfg, deadline)
        if len(given) == 1:  # the hinted solution: turned down
            return replace(out, status=BoundStatus.INFEASIBLE, reason="gate: no path")
        return out

    def solve(restarts: int):  # type: ignore[no-untyped-def]
        seen.clear()
        return solve_subgoal(
            ctx,
            frozenset(),
            frozenset(),
            problem.workspace.fleet.home(),
            1,
            PlannerConfig(search=SearchConfig(path_restarts=restarts)),
            Deadline.after(300),
            paths=gated,
        )

    result = solve(1)
    assert result.feasible, result.reason
    (order,) = [o for o, s in seen.items() if len(s) == 2]
    assert result.order == order  # the first order tried is placed, on its second solution
    first, second = seen[order]
    mobile = problem.workspace.fleet.mobile.name
    q1 = np.asarray(first.configurations[mobile])  # type: ignore[attr-defined]
    q2 = np.asarray(second.configurations[mobile])  # type: ignore[attr-defined]
    assert np.abs(q1 - q2).max() > 1e-3
    assert result.seq is second
    paths_calls = [c for c in result.calls if c.bound == "paths"]
    assert [c.status.value for c in paths_calls] == ["infeasible", "feasible"]
    assert paths_calls[-1].restarts == 1
    without = solve(0)  # every order's first solution turned down, and no other asked for
    assert not without.feasible
    assert without.failed and all(r == ("paths", "gate: no path") for r in without.failed.values())
