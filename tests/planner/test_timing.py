"""The plan's clock (planner.timing) and the joint limits of robot files (planner.robots.limits):
time-optimal rest-to-rest motions against the closed form, the hoist slowed by its load, the
defaults a file without limits gets, and real plans whose sampled speeds and accelerations
stay within the limits the plan embeds."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from helpers import REPO, SHARED_DESIGNS

from planner import load_design
from planner.design import Design
from planner.plan import Plan
from planner.robots.fleet import Fleet, default_fleet_spec, load_fleet, parse_fleet
from planner.robots.limits import DEFAULTS, GRAVITY
from planner.robots.serialize import fleet_from_dict, fleet_to_dict
from planner.run import plan_design
from planner.timing import MIN_PHASE, distinct_samples, stretch_needed, time_path

ARCH = REPO / "samples" / "arch-15.zip"

#: Relative. The timing checks its own samples' finite differences and stretches until they
#: are within the limits, so what is left is floating-point rounding of the times (each
#: step's times are differences of a subgoal's clock, of order 1e-13 s on Δt of 0.1 s).
TOLERANCE = 1e-6


@pytest.fixture(scope="module")
def arch() -> Design:
    return load_design(ARCH)


@pytest.fixture(scope="module")
def fleet(arch: Design) -> Fleet:
    return load_fleet(arch)


def _line(fleet: Fleet, agent: str, joint: str, distance: float, n: int = 21) -> dict:
    """Both agents at home, ``agent``'s ``joint`` moving ``distance`` in n samples."""
    q = {r.name: np.tile(r.home, (n, 1)) for r in fleet.robots}
    r = fleet.robot(agent)
    j = r.joint_names.index(joint)
    q[agent][:, j] += np.linspace(0.0, distance, n)
    return q


def _rest_to_rest(distance: float, v: float, a: float) -> float:
    """The shortest time to move ``distance`` from rest to rest under speed v and acceleration
    a: a trapezoid, or a triangle when v is never reached."""
    if distance >= v * v / a:
        return distance / v + v / a
    return 2 * np.sqrt(distance / a)


@pytest.mark.parametrize(
    ("agent", "joint", "distance"),
    [("crane", "x", 12.0), ("crane", "z", 0.2), ("mobile", "theta", 2.0), ("mobile", "lift", 1.5)],
)
def test_a_straight_move_takes_the_time_optimal_duration(
    fleet: Fleet, agent: str, joint: str, distance: float
) -> None:
    r = fleet.robot(agent)
    j = r.joint_names.index(joint)
    v, a = r.limits.velocity[j], r.limits.acceleration[j]
    t = time_path(_line(fleet, agent, joint, distance), fleet, min_duration=0.0)
    best = _rest_to_rest(distance, v, a)
    # toppra meets the bounds on a grid; between grid points it is a little conservative.
    assert best <= t[-1] <= 1.03 * best


def test_the_hoist_slows_with_a_heavy_load(fleet: Fleet) -> None:
    crane = fleet.crane
    j = crane.joint_names.index("z")
    power = crane.limits.power[j]
    q = _line(fleet, "crane", "z", 10.0)
    empty = time_path(q, fleet)[-1]
    light = time_path(q, fleet, {"crane": 175.0})[-1]
    heavy = time_path(q, fleet, {"crane": 5000.0})[-1]
    assert light == pytest.approx(empty)  # 22 kW lifts 175 kg faster than the hoist's 1 m/s
    v_heavy = power / (5000.0 * GRAVITY)
    assert v_heavy < 0.5 * crane.limits.velocity[j]
    assert heavy > 10.0 / v_heavy
    # Only the holder is slowed: the mobile robot carrying 5 t has no lifting power declared.
    assert time_path(q, fleet, {"mobile": 5000.0})[-1] == pytest.approx(empty)


def test_a_phase_without_motion_lasts_the_shortest_phase(fleet: Fleet) -> None:
    q = {r.name: np.tile(r.home, (5, 1)) for r in fleet.robots}
    np.testing.assert_allclose(time_path(q, fleet), np.linspace(0, MIN_PHASE, 5))


def test_repeated_samples_are_dropped_before_timing(fleet: Fleet) -> None:
    q = _line(fleet, "mobile", "x", 3.0, n=11)
    # An NLP that sat still for two waypoints mid-way, and at the end.
    q = {a: np.concatenate([v[:5], v[4:5], v[4:5], v[5:], v[-1:]]) for a, v in q.items()}
    with pytest.raises(ValueError, match="repeats a sample"):
        time_path(q, fleet)
    keep = distinct_samples(q, fleet)
    assert keep.sum() == 11 and keep[0] and keep[-1]
    t = time_path({a: v[keep] for a, v in q.items()}, fleet)
    assert np.all(np.diff(t) > 0)


def test_the_guard_finds_uniform_times_too_fast(fleet: Fleet) -> None:
    q = _line(fleet, "crane", "x", 12.0)
    Q = np.concatenate([q[r.name] for r in fleet.robots], axis=1)
    v = np.concatenate([r.limits.velocity for r in fleet.robots])
    a = np.concatenate([r.limits.acceleration for r in fleet.robots])
    # 12 m in 12 s at constant speed: 1 m/s, over the trolley's 0.8 m/s, and a jump from rest.
    assert stretch_needed(np.linspace(0, 12, 21), Q, v, a) > 1.25
    assert stretch_needed(time_path(q, fleet), Q, v, a) <= 1 + TOLERANCE


def test_a_robot_file_without_limits_gets_its_types_defaults_listed_as_assumed(
    arch: Design,
) -> None:
    data = default_fleet_spec().model_dump(mode="json", exclude_none=True)
    for robot in data["robots"]:
        for joint in robot["joints"]:
            joint.pop("velocity", None)
            joint.pop("acceleration", None)
    fleet = load_fleet(arch, parse_fleet(data))
    n_joints = sum(r.n_dof for r in fleet.robots)
    assert len(fleet.assumed) == 2 * n_joints
    assert any("crane.x: velocity 0.5 m/s" in a for a in fleet.assumed)
    for r in fleet.robots:
        for kind, v, a in zip(r.joint_kinds, r.limits.velocity, r.limits.acceleration, strict=True):
            assert (v, a) == DEFAULTS[kind]
    # The plan embeds every joint's limits and the words, and reads them back as they were.
    embedded = json.loads(json.dumps(fleet_to_dict(fleet)))
    assert embedded["assumed"] == list(fleet.assumed)
    assert all(
        {"velocity", "acceleration"} <= set(j) for r in embedded["robots"] for j in r["joints"]
    )
    again = fleet_from_dict(embedded, arch)
    assert again.assumed == fleet.assumed
    for r, s in zip(fleet.robots, again.robots, strict=True):
        np.testing.assert_array_equal(r.limits.velocity, s.limits.velocity)
        np.testing.assert_array_equal(r.limits.acceleration, s.limits.acceleration)


def test_the_default_fleet_gives_every_joint_its_limits(fleet: Fleet) -> None:
    assert fleet.assumed == ()
    for r in fleet.robots:
        assert np.all(r.limits.velocity > 0) and np.all(r.limits.acceleration > 0)


def test_a_limit_that_is_not_positive_is_refused() -> None:
    data = default_fleet_spec().model_dump(mode="json", exclude_none=True)
    data["robots"][0]["joints"][0]["velocity"] = 0
    with pytest.raises(Exception, match="greater than 0"):
        parse_fleet(data)


def sampled_ratios(plan: Plan, design: Design) -> tuple[float, float]:
    """The largest finite-difference speed and acceleration of the plan's trajectories, each
    as a fraction of its joint's limit in the fleet the plan embeds. Each step starts and ends
    at rest (the robots stand still at every switch), so its first and last segments count as
    accelerating from rest: 2 |Δq| / Δt²."""
    fleet = fleet_from_dict(plan.robots, design)
    worst_v = worst_a = 0.0
    for step in plan.steps:
        for tr in step.trajectories:
            r = fleet.robot(tr.agent)
            t, q = np.asarray(tr.t), np.asarray(tr.q)
            assert np.all(np.diff(t) > 0), f"{step.element}: samples without time between"
            dt, dq = np.diff(t), np.diff(q, axis=0)
            v = dq / dt[:, None]
            acc = np.diff(v, axis=0) / ((dt[:-1] + dt[1:]) / 2)[:, None]
            ends = 2 * np.stack([dq[0] / dt[0] ** 2, dq[-1] / dt[-1] ** 2])
            worst_v = max(worst_v, float(np.max(np.abs(v) / r.limits.velocity)))
            worst_a = max(
                worst_a,
                float(np.max(np.abs(acc) / r.limits.acceleration, initial=0.0)),
                float(np.max(np.abs(ends) / r.limits.acceleration)),
            )
    return worst_v, worst_a


def _check(plan: Plan, design: Design) -> None:
    assert plan.summary.parts_placed == len(design.elements)
    worst_v, worst_a = sampled_ratios(plan, design)
    assert worst_v <= 1 + TOLERANCE and worst_a <= 1 + TOLERANCE
    # The limits bind somewhere: the plan is timed by them, not slower.
    assert worst_v > 0.9 or worst_a > 0.9
    assert plan.summary.construction_seconds == pytest.approx(sum(s.duration for s in plan.steps))


@pytest.mark.slow  # plans arch-15 with motions: about 20 s
def test_the_arch_plan_moves_within_the_limits(arch: Design) -> None:
    _check(plan_design(arch, {"paths": True}), arch)


@pytest.mark.slow  # plans wall-40 with motions: about 40 s
def test_the_wall_plan_moves_within_the_limits() -> None:
    design = load_design(REPO / "samples" / "wall-40.zip")
    _check(plan_design(design, {"paths": True}), design)


@pytest.mark.slow  # plans the 52 blocks of ../shared/designs/wall_52 with motions: about 50 s
def test_the_shared_wall_plan_moves_within_the_limits() -> None:
    path: Path = SHARED_DESIGNS / "wall_52"
    if not path.exists():
        pytest.skip(f"{path} is not here")
    design = load_design(path)
    _check(plan_design(design, {"paths": True}), design)


@pytest.mark.slow  # plans the 52 blocks of wall_52 without motions: about 25 s
def test_a_wall_with_its_masses_in_grams_is_lifted_at_the_hoists_power(tmp_path: Path) -> None:
    source: Path = SHARED_DESIGNS / "wall_52"
    if not source.exists():
        pytest.skip(f"{source} is not here")
    clean = load_design(source)
    copy = tmp_path / "wall_52"
    shutil.copytree(source, copy)
    doc = json.loads((copy / "elements.json").read_text())
    for e in doc["elements"]:
        # A dirty file: the masses written in grams, 1000 times the blocks' (100 t and more).
        e["mass"] = 1000.0 * clean.element(e["id"]).mass
    (copy / "elements.json").write_text(json.dumps(doc))
    design = load_design(copy)
    plan = plan_design(design, {"paths": False})
    fleet = fleet_from_dict(plan.robots, design)
    crane = fleet.crane
    z = crane.joint_names.index("z")
    slowed = 0
    for step in plan.steps:
        v_loaded = crane.limits.power[z] / (design.element(step.element).mass * GRAVITY)
        assert v_loaded < 0.1 * crane.limits.velocity[z]
        tr = {t.agent: t for t in step.trajectories}
        t = np.asarray(tr[crane.name].t)
        # Without motions the samples are the switching configurations, one per action's end.
        for k, action in enumerate(step.actions):
            if action.action not in ("liftUp", "handover"):
                continue
            q = {a: np.asarray(x.q)[k : k + 2] for a, x in tr.items()}
            rise = abs(q[crane.name][1, z] - q[crane.name][0, z])
            assert rise <= v_loaded * (t[k + 1] - t[k]) + 1e-9
            empty = time_path(q, fleet)[-1]
            assert t[k + 1] - t[k] >= empty * (1 - 1e-3)  # toppra solves each to its grid
            slowed += t[k + 1] - t[k] > 1.5 * empty
    assert slowed > len(plan.steps) // 2
