"""Sampling a plan over time: elements from the stock area through both grippers to their
targets, robots along their trajectories, samples never further apart than asked."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from planner.design import Design
from planner.export.timeline import (
    TIME_EPS,
    _windows,
    densify,
    element_tracks,
    plan_fleet,
    robot_tracks,
    step_starts,
    total_duration,
)
from planner.plan import Plan


@given(
    st.lists(st.floats(0, 1000, allow_nan=False), min_size=1, max_size=30),
    st.floats(0.05, 50),
)
def test_densify_keeps_the_knots_and_bounds_the_gaps(knots: list[float], max_dt: float) -> None:
    t = densify(np.array(knots), max_dt)
    assert np.all(np.diff(t) > TIME_EPS)
    # Samples within TIME_EPS are one: a gap may exceed max_dt by that much, and every knot
    # has a sample within it.
    assert np.all(np.diff(t) <= max_dt + TIME_EPS + 1e-9)
    assert all(np.min(np.abs(t - k)) <= TIME_EPS + 1e-9 for k in knots)


def test_elements_ride_from_the_stock_to_their_targets(tower_plan: Plan, tower: Design) -> None:
    fleet = plan_fleet(tower_plan, tower)
    tracks = element_tracks(tower_plan, tower, fleet)
    starts = step_starts(tower_plan)
    (sx, sy, _), (wx, wy) = tower.site.stock_center, tower.site.stock_size
    for track, step, start in zip(tracks, tower_plan.steps, starts, strict=True):
        assert track.t_appear == start and track.t[0] == start
        x, y = track.T_world_body[0, :2, 3]
        assert abs(x - sx) <= wx / 2 + 1e-6 and abs(y - sy) <= wy / 2 + 1e-6, "not at the stock"
        assert np.allclose(track.T_world_body[-1], tower.element(step.element).T_world_element)
        # At the handover both grippers hold the part where it is: no jump.
        (crane, _, t_off), (mobile, t_on, _) = _windows(step)
        assert t_off == t_on and (crane.agent, mobile.agent) == ("crane", "mobile")
        jumps = np.linalg.norm(np.diff(track.T_world_body[:, :3, 3], axis=0), axis=1)
        assert jumps.max() < 1.0


def test_robots_follow_the_whole_plan(tower_plan: Plan, tower: Design) -> None:
    fleet = plan_fleet(tower_plan, tower)
    tracks = robot_tracks(tower_plan, fleet, max_dt=0.5)
    assert len(tracks) == sum(len(r.shapes) for r in fleet.robots)
    t = tracks[0].t
    assert t[0] == 0.0 and t[-1] == total_duration(tower_plan)
    assert np.diff(t).max() <= 0.5 + 1e-9
    # Each step starts where the last one ended: the shapes move without jumps between steps.
    for track in tracks:
        jumps = np.linalg.norm(np.diff(track.T_world_body[:, :3, 3], axis=0), axis=1)
        assert jumps.max() < 1.5, track.name
