"""Plan replay (planner.verify): a real plan passes, and each kind of defect is reported.

The plan is made by the real planner (P_seq, then the paths of §IV-F) for the first block of
the wall-40 sample; the defects are then put into copies of it by hand.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import coal
import numpy as np
import pytest
import trimesh
from helpers import REPO

from planner import load_design
from planner.bounds import seq_bound
from planner.config import PlannerConfig
from planner.deadline import Deadline
from planner.design import Design
from planner.geometry import pose_to_matrix
from planner.meshes import ElementMeshes, primitive_geometry
from planner.paths import make_plan, plan_paths, to_plan_steps
from planner.plan import Plan
from planner.problem import make_problem
from planner.robots import load_fleet
from planner.robots.serialize import fleet_from_dict, fleet_to_dict
from planner.sampling import densify, robot_points
from planner.verify import VerifyConfig, verify_plan

WALL = REPO / "samples" / "wall-40.zip"
FIRST = "c00-b03"  # the block on the ground nearest the stock area


@pytest.fixture(scope="module")
def design() -> Design:
    return load_design(WALL)


@pytest.fixture(scope="module")
def plan(design: Design) -> Plan:
    """One step: the first block, planned by the real bounds."""
    problem = make_problem(design, [FIRST], [])
    config = PlannerConfig()
    seq = seq_bound(problem, config, Deadline.never())
    assert seq.feasible, seq.reason
    paths = plan_paths(problem, seq, config, Deadline.never())
    assert paths.feasible, paths.reason
    return make_plan(design, problem.fleet, to_plan_steps(paths, extra_timings=[seq]))


def _edit(plan: Plan, agent: str, edit: object) -> Plan:
    """A copy of the plan with ``edit(t, q)`` applied to one agent's trajectory of step 0."""
    doc = json.loads(plan.to_json())
    for tr in doc["steps"][0]["trajectories"]:
        if tr["agent"] == agent:
            t, q = np.array(tr["t"]), np.array(tr["q"])
            edit(t, q)  # type: ignore[operator]
            tr["q"] = q.tolist()
    return Plan.model_validate(doc)


def test_a_real_plan_replays_without_violations(plan: Plan, design: Design) -> None:
    report = verify_plan(plan, design)
    assert report.ok, report.summary()
    assert report.states > 100
    assert report.steps == 1


def test_the_plan_replays_from_its_json_without_the_robot_file(plan: Plan, design: Design) -> None:
    again = Plan.from_json(plan.to_json())
    assert again.robots == plan.robots
    assert verify_plan(again, design).ok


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


def test_a_hook_driven_into_the_ground_is_a_collision_with_its_depth(
    plan: Plan, design: Design
) -> None:
    fleet = load_fleet(design)
    z = fleet.crane.joint_names.index("z")

    def sink(t: np.ndarray, q: np.ndarray) -> None:
        mid = len(t) // 2
        q[mid, z] = fleet.crane.lower[z]  # 5 cm above the ground: the hook reaches below it

    report = verify_plan(_edit(plan, "crane", sink), design)
    hits = [v for v in report.violations if v.kind == "collision"]
    assert hits, report.summary()
    assert any("@ground" in v.bodies for v in hits)
    assert all(v.depth > VerifyConfig().robot_tolerance for v in hits)
    # The state was only at one sample: the run is reported once per pair, with its time.
    t = np.array(plan.steps[0].trajectories[0].t)
    assert any(t[0] < v.time < t[-1] for v in hits)


def _approach(plan: Plan, design: Design, targets: dict[int, float]) -> Plan:
    """A copy of the plan in which the crane waits at the handover from the sample
    ``k_handover - max(targets)`` on, while the mobile robot, at the samples
    ``k_handover - i``, has its gripper at the signed distance ``targets[i]`` (m; < 0
    overlapping) from the block, moving its base and lift only; the handover itself stays as
    planned."""
    fleet = load_fleet(design)
    mobile, crane = fleet.mobile, fleet.crane
    step = plan.steps[0]
    window = next(h for h in step.holding if h.agent == crane.name)
    G = pose_to_matrix(window.grasp_position, window.grasp_quaternion_wxyz)
    traj = {tr.agent: tr for tr in step.trajectories}
    t = np.array(traj[mobile.name].t)
    kh = int(np.argmin(np.abs(t - window.t_end)))
    q_crane = np.array(traj[crane.name].q)
    meshes = ElementMeshes(design)
    gripper = next(s for s in mobile.shapes if s.name == "gripper")
    geom = primitive_geometry(gripper)
    movable = [mobile.joint_names.index(j) for j in ("x", "y", "lift")]

    T_block = crane.tool_pose(q_crane[kh]) @ G

    def distance(q: np.ndarray) -> float:
        T = mobile.kinematics.body_poses(q)[gripper.link] @ gripper.T_link_shape
        return meshes.shape_distance(geom, T, step.element, T_block)

    def wait(t: np.ndarray, q: np.ndarray) -> None:
        q[kh - max(targets) : kh] = q[kh]

    def edit(t: np.ndarray, q: np.ndarray) -> None:
        q_h = q[kh].copy()
        grad = np.zeros(len(q_h))
        for j in movable:
            dq = np.zeros(len(q_h))
            dq[j] = 1e-4
            grad[j] = (distance(q_h + dq) - distance(q_h - dq)) / 2e-4
        into = -grad / np.linalg.norm(grad)  # the way the gripper closes in on the block
        for i, target in targets.items():
            lo, hi = -0.1, 0.1  # along `into`: the distance falls as s grows
            for _ in range(50):
                s = (lo + hi) / 2
                lo, hi = (s, hi) if distance(q_h + s * into) > target else (lo, s)
            assert distance(q_h + s * into) == pytest.approx(target, abs=2e-4)
            q[kh - i] = q_h + s * into

    return _edit(_edit(plan, crane.name, wait), mobile.name, edit)


@pytest.mark.parametrize(
    ("deep", "between", "reported"),
    [(0.006, 0.0015, False), (0.006, 0.02, True), (0.02, 0.0015, True)],
    ids=["stays-in-contact", "leaves-and-comes-back", "cuts-in-too-deep"],
)
def test_a_tool_may_sink_into_what_it_takes_only_while_in_contact_with_it(
    plan: Plan, design: Design, deep: float, between: float, reported: bool
) -> None:
    """The mobile robot's gripper, on its way to take the block at the handover, sinks
    ``deep`` (m) into it, then comes up to ``between`` (m from its surface; 1.5 mm is
    touching: within the 3 mm band) and takes it. Still in contact and 6 mm deep, the overlap
    belongs to the handover; 2 cm away in between, the gripper has let go of the block's
    surface, and the 6 mm are a collision; 2 cm deep is more than CONTACT_SLACK (1 cm) deeper
    than at the handover, a collision however contiguous (contact_run of planner.contact_rules:
    planner.verify and planner.bounds.full share the rule)."""
    edited = _approach(plan, design, {3: 0.05, 2: -deep, 1: between})
    report = verify_plan(edited, design)
    hits = [v for v in report.violations if v.bodies == ("mobile/gripper", f"held:{FIRST}")]
    assert bool(hits) is reported, report.summary()
    assert all(v.depth > VerifyConfig().robot_tolerance for v in hits)


def test_a_joint_beyond_its_limit_is_reported(plan: Plan, design: Design) -> None:
    fleet = load_fleet(design)
    pitch = fleet.crane.joint_names.index("pitch")

    def tilt(t: np.ndarray, q: np.ndarray) -> None:
        q[1, pitch] = fleet.crane.upper[pitch] + 0.05

    report = verify_plan(_edit(plan, "crane", tilt), design)
    limits = [v for v in report.violations if v.kind == "joint_limit"]
    assert len(limits) == 1
    assert limits[0].bodies == ("crane.pitch",)
    assert limits[0].depth == pytest.approx(0.05)


def test_an_element_set_down_off_its_target_is_reported(plan: Plan, design: Design) -> None:
    fleet = load_fleet(design)
    x = fleet.mobile.joint_names.index("x")

    def shift(t: np.ndarray, q: np.ndarray) -> None:
        q[-1, x] += 0.01  # the last sample: the place

    report = verify_plan(_edit(plan, "mobile", shift), design)
    kinds = {v.kind for v in report.violations}
    assert "target" in kinds
    target = next(v for v in report.violations if v.kind == "target")
    assert target.depth == pytest.approx(0.01, abs=1e-3)


@pytest.mark.slow  # 3 s
def test_holders_that_disagree_at_the_handover_are_reported(plan: Plan, design: Design) -> None:
    doc = json.loads(plan.to_json())
    mobile = doc["steps"][0]["holding"][1]
    mobile["grasp_position"][0] += 0.02  # along the gripper's approach axis: 2 cm off the face
    report = verify_plan(Plan.model_validate(doc), design)
    handover = [v for v in report.violations if v.kind == "handover"]
    assert len(handover) == 1
    assert handover[0].depth == pytest.approx(0.02, abs=1e-6)
    grasps = [v for v in report.violations if v.kind == "grasp"]
    assert grasps and all(v.depth == pytest.approx(0.02, abs=2e-3) for v in grasps)


def test_a_step_that_starts_elsewhere_is_discontinuous(plan: Plan, design: Design) -> None:
    start = {t.agent: np.array(t.q[0]) for t in plan.steps[0].trajectories}
    start["mobile"] = start["mobile"] + 0.1
    report = verify_plan(plan, design, start=start)
    assert [v.kind for v in report.violations] == ["continuity"]


def test_a_plan_about_an_unknown_element_is_malformed(plan: Plan, design: Design) -> None:
    doc = json.loads(plan.to_json())
    doc["steps"][0]["element"] = "no-such-block"
    report = verify_plan(Plan.model_validate(doc), design)
    assert [v.kind for v in report.violations] == ["plan"]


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


@pytest.mark.slow  # two montage processes: 4 s
def test_montage_verify_exits_zero_for_a_sound_plan_and_one_for_violations(
    plan: Plan, design: Design, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from planner.cli import main

    good = tmp_path / "good.json"
    good.write_text(plan.to_json())
    assert main(["verify", str(good), "--design", str(WALL)]) == 0
    assert capsys.readouterr().out.startswith("ok: 1 steps")
    fleet = load_fleet(design)
    pitch = fleet.crane.joint_names.index("pitch")

    def tilt(t: np.ndarray, q: np.ndarray) -> None:
        q[1, pitch] = 0.5

    bad = tmp_path / "bad.json"
    bad.write_text(_edit(plan, "crane", tilt).to_json())
    assert main(["verify", str(bad), "--design", str(WALL), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert not doc["ok"] and doc["violations"][0]["kind"] == "joint_limit"
