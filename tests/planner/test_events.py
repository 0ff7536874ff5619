"""The run's events: each type to its JSON object and back, byte for byte; what is refused."""

from __future__ import annotations

import json
from typing import Any, get_args

import pytest

from planner import events as ev
from planner.plan import Backtrack, Failure

FAILURE = {"element": "u", "bound": "rrt", "reason": "no path within 5 s"}
BACK = {"keep": 3, "undone": 2, "elements": ["u", "v"], "reason": "its motion failed: u"}
STEP = {"order": 0, "element": "a"}  # the service's stored form of a step (any JSON object)

#: One object of each type, as the engine, the CLI and the checkpoint write them (keys in the
#: order they have on the wire).
WIRE: list[dict[str, Any]] = [
    {"type": "header", "design_name": "tower", "design_hash": "ab12", "parameters": {"n_max": 2}},
    {"type": "started", "parts_total": 4, "parts_placed": 0},
    {"type": "subgoal_started", "subgoal": 0, "n_h": 2, "parts_placed": 0},
    {
        "type": "subgoal_solved",
        "subgoal": 0,
        "n_h": 2,
        "seconds": 1.5,
        "elapsed": 2.25,
        "parts_placed": 2,
        "steps": [STEP, {"order": 1, "element": "b"}],
        "estimate_left": 3.0,
    },
    {"type": "subgoal_solved", "n_h": 1, "steps": [STEP]},  # a checkpoint's carried-over one
    {"type": "subgoal_failed", "subgoal": 1, "n_h": 1, "seconds": 0.5, "reason": "no pose"},
    {"type": "horizon", "n_h": 1, "why": "the subgoal failed within its budget"},
    {"type": "set_aside", "failures": [FAILURE], "elapsed": 7.0},
    {"type": "retry", "elements": ["u"]},
    {"type": "backtrack", **BACK, "parts_placed": 3, "elapsed": 9.5},
    {"type": "resumed", "retries": {"u": 1}, "backtracks": [BACK]},
    {"type": "finished", "status": "complete", "parts_placed": 4},
]


@pytest.mark.parametrize("wire", WIRE, ids=[f"{w['type']}-{len(w)}" for w in WIRE])
def test_each_type_round_trips_byte_for_byte(wire: dict[str, Any]) -> None:
    event = ev.parse_event(wire)
    assert type(event) is ev.EVENT_CLASSES[wire["type"]]
    assert event.to_dict() == wire
    assert json.dumps(event.to_dict()) == json.dumps(wire)  # the same keys in the same order
    assert type(event).from_dict(wire) == event
    assert ev.parse_event(json.loads(json.dumps(event.to_dict()))) == event


def test_every_type_has_a_class_a_constant_and_an_example() -> None:
    names = set(get_args(ev.EventType))
    assert names == set(ev.EVENT_CLASSES) == {w["type"] for w in WIRE}
    constants = {getattr(ev, n) for n in dir(ev) if n.isupper() and isinstance(getattr(ev, n), str)}
    assert constants == names


def test_records_are_typed_and_written_as_the_plan_writes_them() -> None:
    aside = ev.parse_event({"type": "set_aside", "failures": [FAILURE]})
    assert isinstance(aside, ev.SetAside) and aside.failures == (Failure(**FAILURE),)
    assert aside.elapsed is None and "elapsed" not in aside.to_dict()
    back = Backtrack(**BACK)
    event = ev.Backtracked.of(back, parts_placed=3, elapsed=9.5)
    assert event.backtrack == back
    assert event.to_dict() == {"type": "backtrack", **back.model_dump(), "parts_placed": 3,
                               "elapsed": 9.5}  # fmt: skip
    resumed = ev.parse_event({"type": "resumed"})  # an older CLI's record: nothing carried over
    assert resumed == ev.Resumed(retries={}, backtracks=())


def test_an_unknown_type_is_refused_by_name() -> None:
    with pytest.raises(ev.EventError, match=r"unknown event type 'progress' \(the known ones: "):
        ev.parse_event({"type": "progress", "parts_placed": 3})
    with pytest.raises(ev.EventError, match="unknown event type None"):
        ev.parse_event({"n_h": 2})


def test_a_malformed_event_is_refused_with_what_is_wrong() -> None:
    with pytest.raises(ev.EventError, match="a subgoal_failed event without 'reason'"):
        ev.parse_event({"type": "subgoal_failed", "subgoal": 1, "n_h": 1, "seconds": 0.5})
    with pytest.raises(ev.EventError, match="'elements' is not a list"):
        ev.parse_event({"type": "retry", "elements": "u"})
    with pytest.raises(ev.EventError, match="malformed record"):
        ev.parse_event({"type": "set_aside", "failures": [{"element": "u", "bound": "?"}]})
    with pytest.raises(ev.EventError, match="not a started event"):
        ev.Started.from_dict({"type": "finished", "status": "complete", "parts_placed": 1})


def test_keys_an_event_does_not_know_are_ignored_on_reading() -> None:
    event = ev.parse_event({"type": "horizon", "n_h": 2, "why": "w", "candidates": ["a"]})
    assert event == ev.HorizonChanged(n_h=2, why="w")
