"""P_RRT (planner.bounds.rrt): the OMPL adapter on a toy problem, and a scene where P_full is
trapped — the mobile robot stands behind a wall of placed elements with a narrow door off the
straight line to its handover configuration — solved by the RRT branch of §IV-F and verified.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from helpers import box, obj_bytes

from planner import load_design
from planner.bounds import BoundStatus, seq_bound
from planner.bounds.full import PathProblem, phases_of, solve_full
from planner.bounds.rrt import _ompl_connect, rrt_bound, shortcut, solve_rrt
from planner.config import FullConfig, PathsConfig, PlannerConfig, RrtConfig
from planner.deadline import Deadline
from planner.design import Design
from planner.paths import make_plan, plan_paths, to_plan_steps
from planner.problem import BoundProblem, make_problem
from planner.scene import State
from planner.verify import verify_plan

WALLS = ("wall_w", "wall_e")


def test_the_adapter_finds_the_gap_in_a_wall_and_asks_python_bools() -> None:
    """RRT-Connect in the unit square with a wall at x = 0.5 open only for 0.45 < y < 0.55."""
    kinds = set()

    def valid(x: np.ndarray) -> bool:
        inside = abs(x[0] - 0.5) < 0.05 and not (0.45 < x[1] < 0.55)
        result = not inside
        kinds.add(type(result))
        return result

    motions = []

    def valid_motion(X: np.ndarray) -> bool:
        motions.append(float(np.linalg.norm(np.diff(X, axis=0), axis=1).max(initial=0.0)))
        return all(valid(x) for x in X)

    out = _ompl_connect(
        np.zeros(2),
        np.ones(2),
        np.array([0.1, 0.9]),
        np.array([0.9, 0.9]),
        valid,
        valid_motion,
        RrtConfig(range=0.2),
        5.0,
        lambda: False,
        0.005,
    )
    assert out.status == "exact"
    assert out.path is not None and out.checks > 0
    # OMPL's motion checks came as whole motions, their states no more than 0.005 apart
    assert motions and 0 < max(motions) <= 0.005 + 1e-12
    np.testing.assert_allclose(out.path[0], [0.1, 0.9])
    np.testing.assert_allclose(out.path[-1], [0.9, 0.9])
    # every vertex is valid and the wall is crossed through the gap
    assert all(valid(p) for p in out.path)
    crossing = [
        a + (b - a) * (0.5 - a[0]) / (b[0] - a[0])
        for a, b in zip(out.path[:-1], out.path[1:], strict=True)
        if (a[0] - 0.5) * (b[0] - 0.5) < 0
    ]
    assert crossing and all(0.45 <= c[1] <= 0.55 for c in crossing)
    assert kinds == {bool}


def test_shortcuts_go_straight_to_the_farthest_vertex_in_sight() -> None:
    """Greedy shortcuts in the unit square around the obstacle [0.4, 0.6]²: a zigzag in free
    space becomes its chord; a path over the obstacle keeps the one vertex the chord from the
    start cannot skip; with the time budget gone the path is kept as it is."""

    def free(x: np.ndarray) -> bool:
        return not (0.4 < x[0] < 0.6 and 0.4 < x[1] < 0.6)

    asked: list[tuple[float, ...]] = []

    def motion(a: np.ndarray, b: np.ndarray) -> bool:
        asked.append((*a, *b))
        return all(free(a + (b - a) * t) for t in np.linspace(0.0, 1.0, 201)[1:])

    zigzag = np.array([[0.0, 0.0], [0.1, 0.3], [0.2, 0.0], [0.3, 0.3], [0.35, 0.1]])
    np.testing.assert_array_equal(shortcut(zigzag, motion, float("inf")), zigzag[[0, -1]])

    over = np.array([[0.0, 0.5], [0.2, 0.9], [0.5, 0.9], [0.8, 0.9], [1.0, 0.5]])
    assert not motion(over[0], over[-1])
    out = shortcut(over, motion, float("inf"))
    np.testing.assert_array_equal(out, over[[0, 3, 4]])
    assert all(motion(a, b) for a, b in itertools.pairwise(out))

    asked.clear()
    np.testing.assert_array_equal(shortcut(over, motion, 0.0), over)
    assert not asked  # no motion checked once the budget is gone


def _door(root: Path) -> Design:
    """A 0.6 m block to place at the origin; a wall of two placed elements at y = -4.5 with a
    1.8 m door 3 m east of the straight way north (the east element is 2 m long: the way
    round its end is open too)."""
    meshes = {
        "target": box((0.6, 0.6, 0.4), (0.0, 0.0, 0.2)),
        "wall_w": box((7.0, 0.3, 1.0), (-1.5, -4.5, 0.5)),
        "wall_e": box((2.0, 0.3, 1.0), (4.8, -4.5, 0.5)),
    }
    (root / "meshes").mkdir(parents=True)
    for eid, mesh in meshes.items():
        (root / "meshes" / f"{eid}.obj").write_bytes(obj_bytes(mesh))
    doc = {
        "format": "montage.design/1",
        "name": "door",
        "units": "m",
        "up_axis": "z",
        "site": {"ground_z": 0.0, "stock_area": {"center": [5.0, 0.0, 0.0], "size": [2.0, 2.0]}},
        "elements": [{"id": e, "mesh": f"meshes/{e}.obj", "support": True} for e in meshes],
    }
    (root / "design.json").write_text(json.dumps(doc))
    return load_design(root)


@pytest.fixture(scope="module")
def trapped(tmp_path_factory: pytest.TempPathFactory) -> tuple[Design, BoundProblem]:
    design = _door(tmp_path_factory.mktemp("door"))
    first = make_problem(design, ["target"], WALLS)
    start = first.fleet.home()
    # South of the wall, facing north, the arm above the wall's top.
    start[first.fleet.mobile.name] = np.array([0.0, -8.0, np.pi / 2, 0.6, 0.0, 0.0])
    problem = make_problem(design, ["target"], WALLS, workspace=first.workspace, start=start)
    problem.scene.sync(problem.placed)
    assert problem.scene.check(State(start)).valid
    return design, problem


@pytest.mark.slow  # P_full, then RRT-Connect round a wall: 8 s
def test_p_full_is_trapped_behind_the_wall_and_the_rrt_branch_finds_the_door(
    trapped: tuple[Design, BoundProblem],
) -> None:
    design, problem = trapped
    config = PlannerConfig()
    seq = seq_bound(problem, config, Deadline.never())
    assert seq.feasible, seq.reason
    # The handover (phase 3) brings the mobile robot from behind the wall to the block.
    assert seq.configurations is not None
    assert seq.configurations["mobile"][3][1] > -4.5 > seq.configurations["mobile"][0][1]

    options = PathsConfig(full=FullConfig(smooth_steps=10), rrt=RrtConfig(phase_time=90, t_max=90))
    paths = plan_paths(problem, seq, replace(config, paths=options), Deadline.never())
    assert paths.feasible, paths.reason
    assert paths.branch == "rrt"
    full, rrt, smooth = paths.records
    assert (full.bound, full.status) == ("full", BoundStatus.INFEASIBLE)
    assert "handover" in full.reason
    assert (rrt.bound, rrt.status, rrt.phases) == ("rrt", BoundStatus.FEASIBLE, (3,))
    assert smooth.bound == "smooth" and smooth.phases == (3,)
    assert paths.phases[2].method in ("smooth", "rrt")
    assert paths.rrt_steps == (0,)

    # The path goes through a gap: where the base crosses the wall line once, it is clear of
    # both walls by the base's half-width — through the door, or round the short east wall's
    # end (RRT-Connect took either, by the state of OMPL's process-wide generator).
    q = paths.phases[2].path.q
    assert q is not None
    xy = q["mobile"][:, :2]
    crossings = [
        a + (b - a) * (-4.5 - a[1]) / (b[1] - a[1])
        for a, b in itertools.pairwise(xy)
        if (a[1] + 4.5) * (b[1] + 4.5) < 0
    ]
    assert len(crossings) == 1
    x = float(crossings[0][0])
    walls = [design.element(w).aabb_world[:, 0] for w in WALLS]
    assert all(x < lo - 0.2 or x > hi + 0.2 for lo, hi in walls), (x, walls)

    # ... and the smoothed plan replays with the exact meshes without a violation.
    plan = make_plan(design, problem.fleet, to_plan_steps(paths, extra_timings=[seq]))
    report = verify_plan(plan, design, placed=WALLS, start=problem.start)
    assert report.ok, report.summary()
    assert plan.steps[0].used_rrt and plan.summary.rrt_percent == 100.0


@pytest.mark.slow
def test_rrt_bound_answers_for_every_phase(trapped: tuple[Design, BoundProblem]) -> None:
    _, problem = trapped
    config = PlannerConfig()
    seq = seq_bound(problem, config, Deadline.never())
    pp = PathProblem(problem, seq)
    # The first phases are short: the crane picks and lifts in free space.
    quick = replace(config, paths=PathsConfig(rrt=RrtConfig(phase_time=20)))
    sol = solve_rrt(pp, quick, Deadline.never(), only=[1, 2])
    assert sol.feasible and sol.checks > 0
    for p in sol.paths:
        assert p.q is not None
        for agent in p.phase.q0:
            np.testing.assert_allclose(p.q[agent][0], p.phase.q0[agent])
            np.testing.assert_allclose(p.q[agent][-1], p.phase.q1[agent])
        assert np.all(p.q["mobile"] == p.phase.q0["mobile"])  # the mobile robot waits
    smooth = solve_full(pp, config, Deadline.never(), only=[1], init=sol.initial())
    assert smooth.feasible and smooth.paths[0].method == "nlp"
    result = rrt_bound(pp, config, Deadline.after(-1.0))
    assert result.status is BoundStatus.TIMEOUT


def test_a_motion_is_valid_as_its_states_one_by_one(trapped: tuple[Design, BoundProblem]) -> None:
    """``PathChecker.valid_motion`` (the motion validator's query: the scene checks all states
    at once, a state it rejects is asked again alone) agrees with ``PathChecker.valid`` state
    by state, in every phase of the subgoal — contacts at the phase's ends exempt as there."""
    _, problem = trapped
    seq = seq_bound(problem, PlannerConfig(), Deadline.never())
    assert seq.feasible, seq.reason
    pp = PathProblem(problem, seq)
    checker = pp.cache.checker(problem)
    rng = np.random.default_rng(5)
    answers = set()
    for phase in phases_of(problem, seq):
        problem.scene.sync(phase.placed)
        for trial in range(12):
            # From the phase's start toward its end (touching what it touches there), or
            # toward a random nearby configuration.
            t = np.linspace(0.0, 1.0, 25)[:, None]
            q = {}
            for a, q0 in phase.q0.items():
                q1 = phase.q1[a] if trial % 2 else q0 + rng.normal(scale=0.6, size=q0.shape)
                q[a] = (1 - t) * q0 + t * q1
            one_by_one = all(
                checker.valid(phase, {a: v[i] for a, v in q.items()}) for i in range(len(t))
            )
            assert checker.valid_motion(phase, q) == one_by_one, (phase.label, trial)
            answers.add(one_by_one)
    assert answers == {True, False}
