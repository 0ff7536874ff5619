"""Live review: a job's events folded into its state; the candidate parts."""

from __future__ import annotations

from frontend._live import LiveStatus, candidates
from planner import Design

#: A stream as the service stores it (engine events between the job's own).
EVENTS = [
    (1, "job_queued", {"design_id": 1}),
    (2, "job_started", {"attempt": 1}),
    (3, "started", {"parts_total": 3, "parts_placed": 0}),
    (4, "subgoal_started", {"subgoal": 0, "n_h": 2, "parts_placed": 0}),
    (5, "subgoal_failed", {"subgoal": 0, "n_h": 2, "seconds": 4.5, "reason": "no order"}),
    (6, "horizon", {"n_h": 1, "why": "the subgoal failed within its budget"}),
    (7, "subgoal_started", {"subgoal": 0, "n_h": 1, "parts_placed": 0}),
    (
        8,
        "subgoal_solved",
        {
            "subgoal": 0,
            "n_h": 1,
            "seconds": 1.25,
            "parts_placed": 1,
            "steps": [{"order": 0, "element": "left"}],
            "estimate_left": 2.5,
        },
    ),
    (9, "set_aside", {"failures": [{"element": "top", "bound": "seq", "reason": "no grasp"}]}),
]


def test_events_fold_into_the_job_state() -> None:
    live = LiveStatus()
    announced = [live.apply(seq, kind, data) for seq, kind, data in EVENTS]
    assert announced == [False] * 7 + [True, False]
    assert live.status == "running" and not live.final
    assert (live.total, live.placed, live.subgoal, live.n_h) == (3, 1, 0, 1)
    assert live.estimate_left == 2.5
    times = [(s.seconds, s.solved, s.n_h) for s in live.subgoals]
    assert times == [(4.5, False, 2), (1.25, True, 1)]
    # Each part set aside reads in words, with what to change and the solver's detail last.
    assert list(live.set_aside) == ["top"]
    assert live.set_aside["top"].startswith("top was not placed: no pick, handover and place")
    assert live.set_aside["top"].endswith("technical detail: no grasp</sub>")
    assert live.last_failure == "no order"
    assert live.last_seq == 9
    live.apply(10, "job_finished", {"status": "failed"})
    assert live.final and live.status == "failed"


def test_an_event_naming_the_attempted_parts_is_used() -> None:
    live = LiveStatus()
    live.apply(1, "subgoal_started", {"subgoal": 3, "n_h": 1, "elements": ["x", "y"]})
    assert live.attempting == ("x", "y")
    live.apply(2, "subgoal_solved", {"subgoal": 3, "parts_placed": 4, "steps": []})
    assert live.attempting == ()


def test_candidates_rest_on_the_ground_or_on_placed_parts(wall_design: Design) -> None:
    nb, supports = wall_design.neighbors, set(wall_design.supports)
    assert candidates(nb, supports, []) == ["left", "right"]
    assert candidates(nb, supports, ["left"]) == ["right", "top"]
    assert candidates(nb, supports, ["left"], excluded=["top"]) == ["right"]
    assert candidates(nb, supports, ["left", "right", "top"]) == []


def test_a_run_that_goes_back_undoes_steps_in_the_review() -> None:
    live = LiveStatus(placed=5, set_aside={"u": "no path"})
    assert live.apply(1, "backtrack", {"keep": 3, "undone": 2, "elements": ["u"]})
    assert (live.placed, live.undo_from, live.set_aside) == (3, 3, {})
    live.apply(2, "backtrack", {"keep": 4, "undone": 1, "elements": []})
    assert live.undo_from == 3  # the earlier point stands until the review has dropped them
