"""The review's timeline: interpolation, who carries the element, what is placed when."""

from __future__ import annotations

import numpy as np
import pytest
from frontend_helpers import make_step, translation_tool
from hypothesis import given
from hypothesis import strategies as st

from frontend._timeline import StepMotion, Timeline, interpolate, shared_length, step_seconds

HOME = {"crane": np.full(6, -1.0), "mobile": np.full(6, -2.0)}


@given(
    st.lists(st.floats(-10, 10), min_size=1, max_size=8),
    st.floats(-20, 20),
)
def test_interpolation_stays_between_neighbouring_samples(values: list[float], at: float) -> None:
    t = np.arange(len(values), dtype=float) * 1.5
    q = np.array(values)[:, None] * np.array([1.0, -2.0])
    out = interpolate(t, q, at)
    i = int(np.clip(np.searchsorted(t, at), 1, max(len(t) - 1, 1)))
    lo = np.minimum(q[i - 1], q[min(i, len(q) - 1)])
    hi = np.maximum(q[i - 1], q[min(i, len(q) - 1)])
    assert np.all(out >= lo - 1e-9) and np.all(out <= hi + 1e-9)


def test_interpolation_hits_samples_and_clamps() -> None:
    t = np.array([0.0, 2.0, 4.0])
    q = np.array([[0.0], [1.0], [3.0]])
    assert interpolate(t, q, 2.0)[0] == pytest.approx(1.0)
    assert interpolate(t, q, 3.0)[0] == pytest.approx(2.0)
    assert interpolate(t, q, -5.0)[0] == 0.0
    assert interpolate(t, q, 9.0)[0] == 3.0


def test_the_element_waits_at_the_pick_pose_then_rides_with_its_holders() -> None:
    motion = StepMotion.of(make_step(0, "a"))
    assert motion.duration == 8.0
    first, at = motion.holder_at(0.5) or (None, None)
    assert first is not None and first.agent == "crane" and at == 2.0
    # Both hold during the handover (4–6 s): the crane, which took it first, keeps it.
    hold, _ = motion.holder_at(5.0) or (None, None)
    assert hold is not None and hold.agent == "crane"
    hold, _ = motion.holder_at(7.0) or (None, None)
    assert hold is not None and hold.agent == "mobile"
    assert motion.holder_at(8.5) is None


def test_frames_place_elements_step_by_step() -> None:
    timeline = Timeline(HOME, [make_step(0, "a"), make_step(1, "b")])
    assert timeline.n == 2
    start = timeline.frame(0, 0.0, translation_tool)
    assert start.placed == frozenset()
    assert start.moving is not None and start.moving.element == "a"
    # Waiting at the pick pose: where the crane's tool is when its hold starts (switch 1).
    assert start.moving.T_world_element[:3, 3] == pytest.approx([0.1, 0.1, 0.1 - 0.5])
    carried = timeline.frame(0, 7.0 / 8.0, translation_tool)
    assert carried.moving is not None and carried.moving.agent == "mobile"
    # Mobile at t = 7 s: halfway between switch 3 (0.3) and 4 (0.4), grasp 0.5 m along x.
    assert carried.moving.T_world_element[:3, 3] == pytest.approx([0.85, 0.35, 0.35])
    done = timeline.frame(1, 0.0, translation_tool)
    assert done.placed == {"a"} and done.moving is not None and done.moving.element == "b"
    end = timeline.frame(5, 0.3, translation_tool)
    assert (end.k, end.u) == (2, 0.0)
    assert end.placed == {"a", "b"} and end.moving is None and end.step == 1


def test_configurations_follow_the_trajectories_and_start_at_home() -> None:
    timeline = Timeline(HOME, [make_step(0, "a")])
    assert timeline.configurations(0, 0.25)["crane"] == pytest.approx(np.full(6, 0.1))
    assert timeline.configurations(1, 0.0)["mobile"] == pytest.approx(np.full(6, 0.4))
    empty = Timeline(HOME)
    assert empty.configurations(0, 0.5)["crane"] == pytest.approx(HOME["crane"])


def test_an_agent_without_a_trajectory_keeps_its_last_configuration() -> None:
    steps = [make_step(0, "a"), make_step(1, "b", agents=("crane",))]
    timeline = Timeline(HOME, steps)
    assert timeline.configurations(1, 0.5)["mobile"] == pytest.approx(np.full(6, 0.4))
    assert timeline.configurations(1, 0.5)["crane"] == pytest.approx(np.full(6, 1.2))


def test_a_step_without_holds_shows_its_element_once_done() -> None:
    timeline = Timeline(HOME, [make_step(0, "a", holds=False)])
    assert "a" not in timeline.frame(0, 0.5, translation_tool).placed
    assert timeline.frame(0, 0.5, translation_tool).moving is None
    assert "a" in timeline.frame(1, 0.0, translation_tool).placed


def test_extend_appends_new_steps_only() -> None:
    timeline = Timeline(HOME, [make_step(0, "a")])
    assert timeline.extend([make_step(0, "a"), make_step(2, "c"), make_step(1, "b")]) == 2
    assert [m.element for m in timeline.motions] == ["a", "b", "c"]
    assert timeline.order_of() == {"a": 0, "b": 1, "c": 2}


def test_a_shared_timeline_runs_as_long_as_the_longest_plan() -> None:
    short = Timeline(HOME, [make_step(0, "a")])
    long = Timeline(HOME, [make_step(0, "b"), make_step(1, "a")])
    assert shared_length([short, long]) == 2
    assert step_seconds([short, long], 1) == 8.0
    assert step_seconds([short, long], 5) == 1.0


def test_truncate_drops_the_steps_a_run_undid() -> None:
    timeline = Timeline(HOME, [make_step(0, "a"), make_step(1, "b"), make_step(2, "c")])
    timeline.truncate(1)
    assert [m.element for m in timeline.motions] == ["a"]
    assert timeline.extend([make_step(1, "d")]) == 1
    assert timeline.order_of() == {"a": 0, "d": 1}
