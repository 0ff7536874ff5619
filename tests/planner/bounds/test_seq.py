"""P_pose and P_seq on a small design in build order; every solution replayed exactly with coal."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from helpers import SHARED_DESIGNS

import planner
from planner.bounds import BoundResult, BoundStatus, pose_bound, seq_bound
from planner.config import PlannerConfig
from planner.deadline import Deadline
from planner.design import Design
from planner.problem import BoundProblem, make_problem
from planner.scene import Held, State

CONFIG = PlannerConfig()


def build_order(design: Design) -> list[str]:
    return [
        e.id
        for e in sorted(
            design.elements,
            key=lambda e: (round(float(e.aabb_world[0, 2]), 2), float(e.com_world[0])),
        )
    ]


def replay(problem: BoundProblem, result: BoundResult) -> None:
    """Every switch of a P_seq solution: within limits, collision-free by coal, in its mode."""
    assert result.configurations is not None
    fleet, scene = problem.fleet, problem.scene
    scene.sync(problem.placed)
    (eid,) = problem.skeleton.elements
    crane, mobile = fleet.crane, fleet.mobile
    holders = {1: (crane,), 2: (crane,), 3: (crane, mobile), 4: (mobile,)}
    grasp = {}
    for k in range(1, 5):
        q = {name: v[k] for name, v in result.configurations.items()}
        for r in fleet.robots:
            assert r.within_limits(q[r.name]), r.limit_violations(q[r.name])
        T_e = result.element_poses[eid][k - 1]
        held = {}
        for r in holders[k]:
            G = np.linalg.solve(r.tool_pose(q[r.name]), T_e)
            held[r.name] = Held(eid, G)
            # stable: the grasp taken is the grasp kept
            np.testing.assert_allclose(grasp.setdefault(r.name, G), G, atol=1e-6)
        v = scene.check(State(q, held))
        assert v.valid, f"switch {k} of {eid}: {v.reason}"
    # pick at the stock with the hook over the centre of mass; fitPose at the target
    T_target = problem.design.element(eid).T_world_element
    np.testing.assert_allclose(result.element_poses[eid][3], T_target, atol=1e-5)
    stock = problem.design.site.stock_center
    com_stock = (
        result.element_poses[eid][0][:3, :3]
        @ np.linalg.solve(T_target[:3, :3], problem.design.element(eid).com_world - T_target[:3, 3])
        + result.element_poses[eid][0][:3, 3]
    )
    np.testing.assert_allclose(com_stock[:2], stock[:2], atol=1e-6)
    hook = crane.tool_pose(result.configurations[crane.name][1])[:3, 3]
    np.testing.assert_allclose(hook[:2], com_stock[:2], atol=1e-5)
    # postLift and preHandover
    V = scene.hulls[eid].vertices
    lifted = V @ result.element_poses[eid][1][:3, :3].T + result.element_poses[eid][1][:3, 3]
    assert lifted[:, 2].min() >= stock[2] + CONFIG.nlp.lift_clearance - 1e-5
    moved = result.element_poses[eid][1][:2, 3] - result.element_poses[eid][0][:2, 3]
    assert np.linalg.norm(moved) <= CONFIG.nlp.lift_radius + 1e-5
    above = V @ result.element_poses[eid][2][:3, :3].T + result.element_poses[eid][2][:3, 3]
    at_target = V @ T_target[:3, :3].T + T_target[:3, 3]
    assert np.all(above[:, 2] >= at_target[:, 2] + CONFIG.nlp.handover_clearance - 1e-5)


def in_build_order(design: Design, workspace, solve) -> None:  # type: ignore[no-untyped-def]
    """Each element in build order, the elements before it placed, the agents starting where
    the last solution ended: ``solve(problem, eid)`` must be feasible and replay exactly."""
    order = build_order(design)
    start = workspace.fleet.home()
    for i, eid in enumerate(order):
        problem = make_problem(design, [eid], order[:i], workspace=workspace, start=start)
        seq = solve(problem, eid)
        assert seq.feasible, seq.reason
        replay(problem, seq)
        start = seq.final_configuration()
        assert start is not None


def test_every_element_of_a_small_design_in_build_order(stack, stack_workspace) -> None:
    def solve(problem: BoundProblem, eid: str) -> BoundResult:
        pose = pose_bound(problem, CONFIG, Deadline.never())
        assert pose.feasible, pose.reason
        hint = {"mobile": pose.configurations["mobile"][-1]}  # type: ignore[index]
        seq = seq_bound(problem.with_hint(hint), CONFIG, Deadline.never())
        assert seq.feasible, seq.reason
        assert seq.configurations is not None
        assert seq.configurations["crane"].shape == (5, 6) and seq.configurations[
            "mobile"
        ].shape == (5, 6)
        assert seq.waypoints == tuple(f"{a} {eid}" for a in ("pick", "liftUp", "handover", "place"))
        assert set(seq.grasps[eid]) == {"crane", "mobile"}
        assert seq.cost == seq.cost and seq.attempts >= 1 and seq.wall_time > 0
        return seq

    in_build_order(stack, stack_workspace, solve)


def test_seq_without_a_pose_hint(stack, stack_workspace) -> None:
    order = build_order(stack)
    problem = make_problem(stack, [order[3]], order[:3], workspace=stack_workspace)
    seq = seq_bound(problem, CONFIG, Deadline.never())
    assert seq.feasible, seq.reason
    replay(problem, seq)


def test_an_expired_deadline_is_a_timeout(stack, stack_workspace) -> None:
    problem = make_problem(stack, ["b0"], workspace=stack_workspace)
    r = seq_bound(problem, CONFIG, Deadline.after(-1.0))
    assert r.status is BoundStatus.TIMEOUT and r.configurations is None


@pytest.mark.slow
def test_wall_52_in_build_order() -> None:
    """The full check of the issue on a real design (the pavilion's run is bench/bounds.py)."""
    wall = planner.load_design(SHARED_DESIGNS / "wall_52")
    order = build_order(wall)
    problem = make_problem(wall, [order[0]])
    start = problem.fleet.home()
    for i, eid in enumerate(order):
        problem = make_problem(wall, [eid], order[:i], workspace=problem.workspace, start=start)
        pose = pose_bound(problem, CONFIG, Deadline.never())
        hint = {"mobile": pose.configurations["mobile"][-1]} if pose.feasible else None  # type: ignore[index]
        seq = seq_bound(problem.with_hint(hint), CONFIG, Deadline.never())
        assert seq.feasible, seq.reason
        replay(problem, seq)
        start = seq.final_configuration()


@pytest.fixture(scope="module")
def recessed(tmp_path_factory: pytest.TempPathFactory) -> Design:
    """A 0.8 x 0.4 x 0.4 m block on the ground whose ends are recessed 4 mm behind a 1 cm
    rim at the edges. The hull's end faces span the rims: the wood under them lies 4 mm
    behind the plane (within the 1 cm a face merged over facets may), and the mobile robot's
    gripper, standing inside the face, pushes on air there."""
    import shapely
    import trimesh

    from tests.planner.bounds.conftest import write_bundle

    east = [(0.4, -0.2), (0.396, -0.19), (0.396, 0.19), (0.4, 0.2)]
    west = [(-x, -y) for x, y in east]
    block = trimesh.creation.extrude_polygon(shapely.Polygon(east + west), 0.4)
    return write_bundle(tmp_path_factory.mktemp("recessed"), {"d": block}, {"d"})


def _tool_gaps(design: Design, problem: BoundProblem, result: BoundResult) -> dict[str, float]:
    """agent → distance (m) of its tool point from the block's mesh where it takes it."""
    from planner.meshes import ElementMeshes

    meshes = ElementMeshes(design)
    assert result.configurations is not None
    fleet = problem.fleet
    out = {}
    for agent, G in result.grasps["d"].items():
        k = 1 if agent == fleet.crane.name else 3  # pick, handover
        T_tool = fleet.robot(agent).tool_pose(result.configurations[agent][k])
        out[agent] = meshes.point_distance("d", T_tool @ G, T_tool[:3, 3])
    return out


def test_a_touch_on_a_recessed_face_moves_to_another_face(recessed: Design, monkeypatch) -> None:
    """The NLP puts the gripper inside an end's hull face, 4 mm off the recessed wood; the
    exact check measures the tool point against the mesh, as the replay does, and the NLP is
    solved again with the gripper on another face. Without that re-solve the attempt fails the
    exact check, and the reason says why."""
    import planner.nlp.solve

    problem = make_problem(recessed, ["d"], [])
    result = seq_bound(problem, CONFIG, Deadline.after(60))
    assert result.feasible, result.reason
    gaps = _tool_gaps(recessed, problem, result)
    assert all(g <= CONFIG.nlp.touch_tolerance for g in gaps.values()), gaps
    monkeypatch.setattr(planner.nlp.solve.ConstructionAttempt, "_another_face", lambda *a: False)
    problem = make_problem(recessed, ["d"], [])
    one = replace(CONFIG, seq=replace(CONFIG.seq, max_attempts=1))  # the warm start only
    without = seq_bound(problem, one, Deadline.after(30))
    assert not without.feasible
    assert "mm from the surface of 'd'" in without.reason


def test_the_lean_nlp_grows_to_the_full_one_where_coal_finds_a_collision(
    stack, stack_workspace, monkeypatch
) -> None:
    """The bounds solve first with a leaner NLP (fewer slots: fewer rows) and move to the full
    one when coal finds a collision in the lean solution. With one slot of each kind the lean
    NLP misses pairs on the stack: those attempts grow, and every answer is still exact."""
    import planner.nlp.solve
    from planner.nlp.construction import lean_shape

    nlp = replace(
        CONFIG.nlp,
        lean_obstacle_slots=1,
        lean_element_slots=1,
        lean_robot_pairs=1,
        lean_element_capsules=1,
    )
    config = replace(CONFIG, nlp=nlp)
    full = stack_workspace.shape("seq", 1, nlp)
    lean = lean_shape(full, nlp)
    rows = [stack_workspace.construction(s, nlp).komo.g.size for s in (lean, full)]
    assert rows[0] < rows[1], rows
    grown: list[str] = []
    original = planner.nlp.solve.ConstructionAttempt._grow

    def grow(self, x):  # type: ignore[no-untyped-def]
        grown.append(self.task.elements[0])
        out = original(self, x)
        assert self.shape == full
        return out

    monkeypatch.setattr(planner.nlp.solve.ConstructionAttempt, "_grow", grow)
    in_build_order(
        stack, stack_workspace, lambda problem, _eid: seq_bound(problem, config, Deadline.never())
    )
    assert grown, "no lean solution collided: the test no longer tests the growth"


def test_the_element_ground_rows_are_left_out_only_where_the_lift_implies_them(
    stack, stack_workspace, tmp_path
) -> None:
    """postLift and preHandover hold every vertex of the carried element above the stock floor
    and above its target: with the stock and every target above the ground, the rows keeping
    the element off the ground at those two switches repeat them. A design with a part sunk
    deeper than the handover clearance below the ground keeps them."""
    from helpers import box

    from tests.planner.bounds.conftest import write_bundle

    nlp = CONFIG.nlp
    shape = stack_workspace.shape("seq", 1, nlp)
    assert shape.lift_keeps_off_ground
    names = [b.name for b in stack_workspace.construction(shape, nlp).komo.g.blocks]
    assert not [n for n in names if n.startswith("above_ground/")], names
    sunk = write_bundle(
        tmp_path / "sunk",
        {"pile": box((0.4, 0.4, 1.0), (0.0, 0.0, -0.2)), "cap": box((0.8, 0.4, 0.2), (0, 0, 0.4))},
        {"pile"},
    )
    ws = make_problem(sunk, ["pile"]).workspace
    shape = ws.shape("seq", 1, nlp)
    assert not shape.lift_keeps_off_ground
    names = [b.name for b in ws.construction(shape, nlp).komo.g.blocks]
    assert {"above_ground/2/0", "above_ground/3/0"} <= set(names), names


def test_the_guess_lifts_the_element_towards_its_handover(
    stack, stack_workspace, monkeypatch
) -> None:
    """The crane's liftUp in the first guess: up by the clearance, and a step of
    ``LIFT_TOWARD`` of postLift's radius towards the handover (where f_path puts it)."""
    import planner.nlp.guess as guess_mod
    import planner.nlp.solve as solve_mod

    guesses = []

    def spy(*args, **kwargs):  # type: ignore[no-untyped-def]
        g = guess_mod.construction_guess(*args, **kwargs)
        guesses.append(g)
        return g

    monkeypatch.setattr(solve_mod, "construction_guess", spy)
    crane = stack_workspace.fleet.crane
    order = build_order(stack)
    for toward in (guess_mod.LIFT_TOWARD, 0.0):
        monkeypatch.setattr(guess_mod, "LIFT_TOWARD", toward)
        guesses.clear()
        problem = make_problem(stack, [order[2]], order[:2], workspace=stack_workspace)
        assert seq_bound(problem, CONFIG, Deadline.never()).feasible
        q = guesses[0].q[crane.name]
        pick, lift, hand = (crane.tool_pose(q[k])[:3, 3] for k in range(3))
        step, ahead = lift[:2] - pick[:2], hand[:2] - pick[:2]
        assert lift[2] - pick[2] == pytest.approx(CONFIG.nlp.lift_clearance + 0.2, abs=1e-3)
        want = min(toward * CONFIG.nlp.lift_radius, np.linalg.norm(ahead) / 2)
        assert np.linalg.norm(step) == pytest.approx(want, abs=1e-3)
        if want > 0:
            assert step @ ahead / (np.linalg.norm(step) * np.linalg.norm(ahead)) > 0.999


def test_the_separating_planes_stay_near_their_guess(stack, stack_workspace, monkeypatch) -> None:
    """The pull of ``NlpConfig.separation_weight``: without it the planes (free variables
    with no cost) drift along the directions their rows leave flat."""
    from planner.config import NlpConfig
    from planner.nlp import komo

    drift: list[float] = []
    solve = komo.KomoNlp.solve

    def spy(self, x0, p, should_stop=None, fixed=None):  # type: ignore[no-untyped-def]
        out = solve(self, x0, p, should_stop, fixed)
        for b in self.x.blocks:
            if b.name.startswith("sep/") and (fixed is None or not fixed[b.start]):
                drift.append(
                    float(
                        np.abs(
                            out.x[b.start : b.start + b.size] - x0[b.start : b.start + b.size]
                        ).max()
                    )
                )
        return out

    monkeypatch.setattr(komo.KomoNlp, "solve", spy)
    medians = {}
    for weight in (CONFIG.nlp.separation_weight, 0.0):
        config = replace(CONFIG, nlp=NlpConfig(separation_weight=weight))
        drift.clear()
        in_build_order(
            stack,
            stack_workspace,
            lambda problem, eid: seq_bound(problem, config, Deadline.never()),  # noqa: B023
        )
        medians[weight] = float(np.median(drift))
    assert medians[CONFIG.nlp.separation_weight] < medians[0.0] / 2
