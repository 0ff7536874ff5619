"""The independent replay (planner.verify): a real plan passes, and each planted fault is found.

The plan is made by the real planner (P_seq, then the paths of §IV-F) for the first block of
the wall-40 sample; the faults are then put into copies of it by hand: a part sunk 10 cm, a
tool 2 cm inside the part it holds, a joint past its limit, a part placed twice, a velocity
and an acceleration past limits a robot file declares, a glTF node 5 mm off.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pygltflib
import pytest
from helpers import REPO

from planner import load_design
from planner.bounds import seq_bound
from planner.config import PlannerConfig
from planner.deadline import Deadline
from planner.design import Design
from planner.export import write_gltf
from planner.paths import make_plan, plan_paths, to_plan_steps
from planner.plan import Plan
from planner.problem import make_problem
from planner.verify import VerifyConfig, VerifyReport, verify_plan
from planner.verify.motion import StepMotion, Window
from planner.verify.robots import read_fleet

WALL = REPO / "samples" / "wall-40.zip"
FIRST = "c00-b03"  # the block on the ground nearest the stock area

Edit = Callable[[np.ndarray, np.ndarray], None]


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


@pytest.fixture(scope="module")
def report(plan: Plan, design: Design) -> VerifyReport:
    return verify_plan(plan, design)


def _doc(plan: Plan) -> dict:
    out: dict = json.loads(plan.to_json())
    return out


def _joint(plan: Plan, agent: str, name: str) -> tuple[int, dict]:
    robot = next(r for r in plan.robots["robots"] if r["name"] == agent)
    i = [j["name"] for j in robot["joints"]].index(name)
    return i, robot["joints"][i]


def _edit(plan: Plan, agent: str, edit: Edit) -> Plan:
    """A copy of the plan with ``edit(t, q)`` applied to one agent's trajectory of step 0."""
    doc = _doc(plan)
    for tr in doc["steps"][0]["trajectories"]:
        if tr["agent"] == agent:
            t, q = np.array(tr["t"]), np.array(tr["q"])
            edit(t, q)
            tr["q"] = q.tolist()
    return Plan.model_validate(doc)


def test_a_real_plan_replays_without_violations(report: VerifyReport) -> None:
    assert report.ok, report.summary()
    assert report.states > 100 and report.steps == 1
    # The default robot file declares every joint's rates, and the plan respects them.
    assert not any("not declared" in n for n in report.notes), report.notes


def test_the_states_are_spaced_so_that_nothing_moves_more_than_the_step(
    plan: Plan, design: Design
) -> None:
    """Between two checked states no corner of any shape's box, nor of the element's, moves
    more than max_step: the bound the spacing uses holds for the true motion."""
    fleet = read_fleet(plan.robots)
    step = plan.steps[0]
    t = np.unique(np.concatenate([tr.t for tr in step.trajectories]))
    q = {
        tr.agent: np.stack(
            [np.interp(t, tr.t, np.asarray(tr.q)[:, j]) for j in range(len(tr.q[0]))], axis=1
        )
        for tr in step.trajectories
    }
    ws = []
    for h in step.holding:
        G = np.eye(4)
        from planner.verify.motion import quat_matrix

        G[:3, :3], G[:3, 3] = quat_matrix(h.grasp_quaternion_wxyz), h.grasp_position
        ws.append(Window(h.agent, h.t_start, h.t_end, G))
    V = design.element(FIRST).vertices
    lo, hi = V.min(axis=0), V.max(axis=0)
    motion = StepMotion(fleet, t, q, ws, (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2)
    s = motion.dense(0.01)
    # Points on each shape's reach: none of its points is farther from its centre.
    ball = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) / np.sqrt(3)
    ball = np.concatenate([ball, np.eye(3), -np.eye(3)])
    moved = 0.0
    for r in fleet.robots:
        for sh in r.shapes:
            T = s.bodies[r.name][:, sh.body] @ sh.T_body
            P = np.einsum("nij,kj->nki", T[:, :3, :3], ball * sh.reach) + T[:, None, :3, 3]
            moved = max(moved, float(np.linalg.norm(np.diff(P, axis=0), axis=2).max()))
    P = np.einsum("nij,kj->nki", s.T_element[:, :3, :3], V) + s.T_element[:, None, :3, 3]
    moved = max(moved, float(np.linalg.norm(np.diff(P, axis=0), axis=2).max()))
    assert 0.005 < moved <= 0.01 + 1e-9
    assert len(s.t) > 3 * len(t)


def test_a_part_sunk_10_cm_is_found(plan: Plan, design: Design) -> None:
    """The mobile robot lowers its lift 10 cm more over the last samples: the block ends
    10 cm under its target, in the ground."""
    lift, _ = _joint(plan, "mobile", "lift")

    def sink(t: np.ndarray, q: np.ndarray) -> None:
        q[-3:, lift] -= np.array([0.03, 0.07, 0.10])

    rep = verify_plan(_edit(plan, "mobile", sink), design)
    target = [v for v in rep.violations if v.kind == "target"]
    assert target and target[0].depth == pytest.approx(0.10, abs=2e-3)
    ground = [v for v in rep.violations if v.bodies == (f"held:{FIRST}", "@ground")]
    assert ground and max(v.depth for v in ground) == pytest.approx(0.10, abs=2e-3)


def test_a_tool_2_cm_inside_the_part_it_holds_is_found(plan: Plan, design: Design) -> None:
    """The crane's grasp puts the block 2 cm higher in the hook (its approach is -z): the
    hook is 2 cm inside the block for as long as it holds it."""
    doc = _doc(plan)
    crane = next(h for h in doc["steps"][0]["holding"] if h["agent"] == "crane")
    crane["grasp_position"][2] += 0.02
    rep = verify_plan(Plan.model_validate(doc), design)
    inside = [v for v in rep.violations if v.kind == "grasp" and v.bodies[0] == "crane/hook"]
    assert inside, rep.summary()
    assert max(v.depth for v in inside) == pytest.approx(0.02, abs=3e-3)
    held = [v for v in inside if v.bodies[1] == f"held:{FIRST}"]
    assert held and held[0].t_end - held[0].time > 1.0  # all the way, not one state


def test_a_tool_touching_the_part_it_holds_is_no_fault(report: VerifyReport) -> None:
    """The planned hook rests on the block's top face: in contact, within 2 mm."""
    assert not [v for v in report.violations if v.kind == "grasp"]


def test_a_joint_past_its_limit_is_found(plan: Plan, design: Design) -> None:
    pitch, spec = _joint(plan, "crane", "pitch")

    def tilt(t: np.ndarray, q: np.ndarray) -> None:
        q[1, pitch] = spec["limits"]["upper"] + 0.05

    rep = verify_plan(_edit(plan, "crane", tilt), design)
    limits = [v for v in rep.violations if v.kind == "joint_limit"]
    assert len(limits) == 1
    assert limits[0].bodies == ("crane.pitch",)
    assert limits[0].depth == pytest.approx(0.05)


def test_a_part_placed_twice_is_found(plan: Plan, design: Design) -> None:
    doc = _doc(plan)
    again = json.loads(json.dumps(doc["steps"][0]))
    again["order"] = 1
    doc["steps"].append(again)
    rep = verify_plan(Plan.model_validate(doc), design)
    twice = [v for v in rep.violations if "placed twice" in v.detail]
    assert len(twice) == 1 and twice[0].step == 1
    assert twice[0].element == FIRST


def _declare(plan: Plan, agent: str, joint: str, **limits: float) -> Plan:
    doc = _doc(plan)
    robot = next(r for r in doc["robots"]["robots"] if r["name"] == agent)
    next(j for j in robot["joints"] if j["name"] == joint).update(limits)
    return Plan.model_validate(doc)


def _peak_rates(plan: Plan, agent: str, joint: str) -> tuple[float, float]:
    i, _ = _joint(plan, agent, joint)
    tr = next(tr for tr in plan.steps[0].trajectories if tr.agent == agent)
    t, q = np.asarray(tr.t), np.asarray(tr.q)[:, i]
    dt = np.diff(t)
    v = np.diff(q)[dt > 0] / dt[dt > 0]
    a = np.diff(v) / ((dt[dt > 0][:-1] + dt[dt > 0][1:]) / 2)
    return float(np.abs(v).max()), float(np.abs(a).max())


def test_a_velocity_past_a_declared_limit_is_found(plan: Plan, design: Design) -> None:
    v_peak, a_peak = _peak_rates(plan, "crane", "x")
    assert v_peak > 0.1
    slow = _declare(plan, "crane", "x", velocity=v_peak / 2, acceleration=10 * a_peak)
    rep = verify_plan(slow, design)
    fast = [v for v in rep.violations if v.kind == "velocity"]
    assert fast and fast[0].bodies == ("crane.x",)
    assert max(v.depth for v in fast) == pytest.approx(v_peak, rel=1e-6)
    assert not [v for v in rep.violations if v.kind == "acceleration"]
    assert not any("crane.x" in n.split(":")[1] for n in rep.notes if "velocity" in n)
    # The same limits with room to spare: nothing to report.
    roomy = _declare(plan, "crane", "x", velocity=2 * v_peak, acceleration=2 * a_peak)
    assert verify_plan(roomy, design).ok


def test_an_acceleration_past_a_declared_limit_is_found(plan: Plan, design: Design) -> None:
    _v_peak, a_peak = _peak_rates(plan, "crane", "z")
    rep = verify_plan(_declare(plan, "crane", "z", acceleration=a_peak / 3), design)
    hard = [v for v in rep.violations if v.kind == "acceleration"]
    assert hard and max(v.depth for v in hard) == pytest.approx(a_peak, rel=1e-6)


def _shift_node(path: Path, element: str, dz: float) -> pygltflib.GLTF2:
    """The glTF with the element's translation keyframes moved by ``dz`` (m, plan's z)."""
    doc = pygltflib.GLTF2().load(str(path))
    node = next(i for i, n in enumerate(doc.nodes) if (n.extras or {}).get("element") == element)
    blob = bytearray(doc.binary_blob())
    for anim in doc.animations:
        for ch in anim.channels:
            if ch.target.node == node and ch.target.path == "translation":
                acc = doc.accessors[anim.samplers[ch.sampler].output]
                view = doc.bufferViews[acc.bufferView]
                start = (view.byteOffset or 0) + (acc.byteOffset or 0)
                values = np.frombuffer(blob, "<f4", acc.count * 3, start).reshape(-1, 3).copy()
                values[:, 2] += dz  # the node hangs from the z-up root: its own z is up
                blob[start : start + values.nbytes] = values.astype("<f4").tobytes()
    doc.set_binary_blob(bytes(blob))
    return doc


def test_a_gltf_node_5_mm_off_is_found(plan: Plan, design: Design, tmp_path: Path) -> None:
    glb = write_gltf(plan, design, tmp_path / "plan.glb")
    exported = verify_plan(plan, design, gltf=glb)
    # The exporter's keyframes follow the plan's arcs: within the 1 mm of the check.
    assert not [v for v in exported.violations if v.kind == "export"]
    rep = verify_plan(plan, design, gltf=_shift_node(glb, FIRST, 0.005))
    off = [v for v in rep.violations if v.kind == "export"]
    assert off and max(v.depth for v in off) == pytest.approx(0.005, abs=1e-3)


def test_a_hook_driven_into_the_ground_between_samples_is_found(plan: Plan, design: Design) -> None:
    """One sample lowered to the hook's lowest joint value: the hook (12 cm radius) reaches
    below the ground there, and the replay finds the run with its depth."""
    z, spec = _joint(plan, "crane", "z")

    def sink(t: np.ndarray, q: np.ndarray) -> None:
        q[len(t) // 2, z] = spec["limits"]["lower"]

    rep = verify_plan(_edit(plan, "crane", sink), design)
    hits = [v for v in rep.violations if v.kind == "collision" and "@ground" in v.bodies]
    assert hits, rep.summary()
    assert all(v.depth > VerifyConfig().robot_tolerance for v in hits)


def test_a_plan_about_an_unknown_element_is_malformed(plan: Plan, design: Design) -> None:
    doc = _doc(plan)
    doc["steps"][0]["element"] = "no-such-block"
    rep = verify_plan(Plan.model_validate(doc), design)
    assert [v.kind for v in rep.violations] == ["plan"]
    assert "no-such-block" in rep.violations[0].detail


def test_a_plan_without_robots_says_so(plan: Plan, design: Design) -> None:
    doc = _doc(plan)
    doc["robots"] = {}
    rep = verify_plan(Plan.model_validate(doc), design)
    assert not rep.ok and rep.violations[0].bodies == ("robots",)
    assert "robots" in rep.violations[0].detail


def test_a_step_that_starts_elsewhere_is_discontinuous(plan: Plan, design: Design) -> None:
    start = {t.agent: np.array(t.q[0]) for t in plan.steps[0].trajectories}
    start["mobile"] = start["mobile"] + 0.1
    rep = verify_plan(plan, design, start=start)
    assert [v.kind for v in rep.violations] == ["continuity"]


@pytest.mark.slow  # two montage processes: 4 s
def test_montage_verify_exits_zero_for_a_sound_plan_and_one_for_violations(
    plan: Plan, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from planner.cli import main

    good = tmp_path / "good.json"
    good.write_text(plan.to_json())
    assert main(["verify", str(good), "--design", str(WALL)]) == 0
    assert capsys.readouterr().out.startswith("ok: 1 steps")
    pitch, _ = _joint(plan, "crane", "pitch")

    def tilt(t: np.ndarray, q: np.ndarray) -> None:
        q[1, pitch] = 0.5

    bad = tmp_path / "bad.json"
    bad.write_text(_edit(plan, "crane", tilt).to_json())
    assert main(["verify", str(bad), "--design", str(WALL), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    # the joint past its limit; the jump there breaks the declared rates too
    assert not doc["ok"] and "joint_limit" in {v["kind"] for v in doc["violations"]}
    assert "notes" in doc
