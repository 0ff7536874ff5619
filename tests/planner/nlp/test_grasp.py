"""Where the crane takes an element (planner.nlp.grasp): a face its hook meets squarely, or its
sling; and the collision world holding a tool to the grasp tolerance (issue 24)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from helpers import SHARED_DESIGNS

from planner import Design, load_design
from planner.config import SceneConfig
from planner.nlp.construction import NlpShape
from planner.nlp.grasp import CraneHold, crane_hold, square_angle, tool_tilt
from planner.nlp.instance import ElementData, element_data
from planner.robots import RobotFileError, default_fleet_spec, load_fleet, parse_fleet
from planner.robots.fleet import Fleet
from planner.scene import Held, Scene, State

SHAPE = NlpShape("seq", 1, 24, 16, 10, 4, 4, 4)
TOL = SceneConfig().grasp_tolerance


@pytest.fixture(scope="module")
def vault() -> Design:
    return load_design(SHARED_DESIGNS / "crossvault_184")


@pytest.fixture(scope="module")
def wall() -> Design:
    return load_design(SHARED_DESIGNS / "wall_52")


def _holds(design: Design, fleet: Fleet) -> list[tuple[ElementData, CraneHold]]:
    scene = Scene(design, fleet)
    out = []
    for e in design.elements:
        d = element_data(design, scene, e.id, SHAPE, 40.0)
        out.append((d, crane_hold(d, fleet.crane, TOL, 0.04, fleet.crane.sling_drop)))
    return out


def test_the_hooks_reach_is_its_tilt_and_the_angle_its_radius_allows(wall: Design) -> None:
    crane = load_fleet(wall).crane
    # ±0.1 rad of roll and pitch tilt the axis by up to acos(cos² 0.1) = 0.141 rad.
    assert tool_tilt(crane) == pytest.approx(math.acos(math.cos(0.1) ** 2), abs=1e-6)
    # The 0.12 m hook goes r(1 − cos θ) behind the face: 2 mm at 0.183 rad.
    assert square_angle(crane, TOL) == pytest.approx(math.acos(1 - TOL / 0.12), abs=1e-9)


def test_level_bricks_are_taken_on_their_top_face(wall: Design) -> None:
    for d, hold in _holds(wall, load_fleet(wall)):
        assert not hold.sling and hold.square, d.id
        up = d.T_stock[:3, :3] @ d.planes[hold.face, :3]
        assert up[2] > math.cos(0.33), d.id  # within the hook's reach of level


def test_steep_voussoirs_hang_from_the_sling_above_their_top(vault: Design) -> None:
    fleet = load_fleet(vault)
    drop = fleet.crane.sling_drop
    assert drop is not None
    holds = _holds(vault, fleet)
    slung = [(d, h) for d, h in holds if h.sling]
    assert 0 < len(slung) < len(holds)  # the flat keystones on their face, the steep slung
    reach = tool_tilt(fleet.crane) + square_angle(fleet.crane, TOL)
    for d, h in holds:
        if not h.sling:  # a face the hook meets within its reach
            assert (d.T_stock[:3, :3] @ d.planes[h.face, :3])[2] >= math.cos(reach) - 1e-9
    for d, h in slung:
        R, p = d.T_stock[:3, :3], d.T_stock[:3, 3]
        assert "squarely" in h.why
        # The level plane is drop above the element's highest point at the stock.
        n_world = R @ h.plane[:3]
        assert n_world == pytest.approx([0, 0, 1], abs=1e-9)
        z_plane = p[2] + h.plane[3]
        top = float(np.max((R @ d.vertices)[2]) + p[2])
        assert z_plane == pytest.approx(top + drop, abs=1e-9)


def test_without_a_sling_the_steep_voussoirs_cannot_be_taken_and_it_says_why(
    vault: Design,
) -> None:
    doc = default_fleet_spec().model_dump(mode="json", exclude_none=True)
    del doc["robots"][0]["tool"]["sling"]
    fleet = load_fleet(vault, parse_fleet(doc))
    assert fleet.crane.sling_drop is None
    holds = _holds(vault, fleet)
    stuck = [h for _, h in holds if not h.square]
    assert stuck and all("no sling" in h.why and "squarely" in h.why for h in stuck)
    assert all(h.face >= 0 for _, h in holds)


def test_a_sling_that_drops_nowhere_is_refused_naming_the_field() -> None:
    doc = yaml.safe_load(yaml.safe_dump(default_fleet_spec().model_dump(mode="json")))
    doc["robots"][0]["tool"]["sling"] = {"drop": -0.2}
    with pytest.raises(RobotFileError, match="drop"):
        parse_fleet(doc)


def test_a_tool_sunk_into_the_element_it_holds_collides_a_touch_does_not(wall: Design) -> None:
    fleet = load_fleet(wall)
    scene = Scene(wall, fleet)
    crane = fleet.crane
    e = wall.elements[-1]
    q = crane.home.copy()
    T_tool = crane.tool_pose(q)
    V = e.vertices @ e.T_world_element[:3, :3].T  # the element's orientation, origin at 0
    top = float(V[:, 2].max())
    centre = V[V[:, 2] > top - 1e-6].mean(axis=0)  # the middle of its top face
    for sink, bad in ((0.0, False), (0.001, False), (0.02, True)):
        T = np.eye(4)
        T[:3, :3] = T_tool[:3, :3].T @ e.T_world_element[:3, :3]
        # The top face's centre `sink` above the tool point: the hook `sink` into the brick.
        T[:3, 3] = T_tool[:3, :3].T @ (np.array([0.0, 0.0, sink]) - centre)
        state = State({crane.name: q}, {crane.name: Held(e.id, T)})
        v = scene.check(state)
        hook = [c for c in v.collisions if c.a == "crane/hook" and c.b == f"held:{e.id}"]
        assert bool(hook) == bad, (sink, v.reason)
        if bad:
            assert -hook[0].distance == pytest.approx(sink, abs=2e-3)
        M = {crane.name: q[None]}
        assert (scene.first_invalid(M, {crane.name: Held(e.id, T)}) == 0) == (not v.valid)


def test_p_seq_says_why_a_crane_without_a_sling_cannot_take_a_steep_voussoir(
    vault: Design,
) -> None:
    from planner.bounds import seq_bound
    from planner.config import PlannerConfig
    from planner.deadline import Deadline
    from planner.problem import make_problem

    doc = default_fleet_spec().model_dump(mode="json", exclude_none=True)
    del doc["robots"][0]["tool"]["sling"]
    fleet = load_fleet(vault, parse_fleet(doc))
    eid = next(d.id for d, h in _holds(vault, fleet) if not h.square)
    problem = make_problem(vault, [eid], fleet=fleet)
    seq = seq_bound(problem, PlannerConfig(), Deadline.after(60.0))
    assert not seq.feasible
    assert f"cannot take {eid!r}" in seq.reason and "squarely" in seq.reason, seq.reason
    assert "no sling" in seq.reason
