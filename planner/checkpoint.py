"""Checkpoints of a planning run: the run's events as JSON lines, and the partial plan in them.

After every solved subgoal the run has emitted its steps (``subgoal_solved``) and, for elements
it had to set aside, their diagnoses (``set_aside``); where it went back, the steps it undid
(``backtrack``). Appending those events (:mod:`planner.events`) to a file, one JSON object per
line after a :class:`~planner.events.Header`, flushed and synced, is enough to resume the run
exactly: the partial plan rebuilt by :func:`partial_plan` carries the placed steps, the horizon
history and the failures, and the horizon loop continues from it with the same seeds.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from planner.events import (
    BACKTRACK,
    EVENT_CLASSES,
    RESUMED,
    RETRY,
    SET_ASIDE,
    SUBGOAL_SOLVED,
    Backtracked,
    EventDict,
    Header,
    Resumed,
    Retry,
    SetAside,
    SubgoalSolved,
    parse_event,
)
from planner.plan import Backtrack, Failure, Plan, PlanStep, PlanSummary, bound_seconds

#: The events a resume needs; the others (a subgoal's start or failure, a change of n_h, the
#: run's start and end) are not written.
RESUME_EVENTS = frozenset({SUBGOAL_SOLVED, SET_ASIDE, RETRY, BACKTRACK, RESUMED})


class CheckpointWriter:
    """Appends a run's events to a JSON-lines file, header first."""

    def __init__(self, path: Path, design_name: str, design_hash: str, params: dict[str, Any]):
        """Start (or truncate) the checkpoint file of a run."""
        self.path = path
        header = Header(design_name=design_name, design_hash=design_hash, parameters=params)
        path.write_text(json.dumps(header.to_dict()) + "\n")

    def __call__(self, event: EventDict) -> None:
        """Record an event that a resume needs (others are skipped)."""
        if event["type"] not in RESUME_EVENTS:
            return
        with self.path.open("a") as fh:
            fh.write(json.dumps(event) + "\n")
            fh.flush()
            os.fsync(fh.fileno())


def read_events(path: Path) -> list[EventDict]:
    """The events of a checkpoint file; a torn last line (a crash mid-write) is dropped."""
    events = []
    for line in path.read_text().splitlines():
        try:
            events.append(json.loads(line))
        except json.JSONDecodeError:
            break
    return events


def partial_plan(events: Iterable[EventDict]) -> Plan:
    """The plan a run had made when it wrote these events (objects of other types are skipped;
    an event of a known type that is malformed raises :class:`~planner.events.EventError`)."""
    header = Header()
    steps: list[PlanStep] = []
    horizon: list[int] = []
    failures: list[Failure] = []
    retries: dict[str, int] = {}
    backtracks: list[Backtrack] = []
    elapsed = 0.0
    for e in events:
        elapsed = max(elapsed, float(e.get("elapsed", 0.0)))
        if e["type"] not in EVENT_CLASSES:
            continue
        ev = parse_event(e)
        if isinstance(ev, Header):
            header = ev
        elif isinstance(ev, SubgoalSolved):
            steps += [PlanStep.model_validate(s) for s in ev.steps]
            horizon.append(int(ev.n_h))
        elif isinstance(ev, SetAside):
            failures += ev.failures
        elif isinstance(ev, Retry):
            again = set(ev.elements)
            for element in again:
                retries[element] = retries.get(element, 0) + 1
            failures = [f for f in failures if f.element not in again and f.bound != "stab"]
        elif isinstance(ev, Resumed):  # a resumed run's state carried over from its checkpoint
            retries = {str(k): int(v) for k, v in ev.retries.items()}
            backtracks = list(ev.backtracks)
        elif isinstance(ev, Backtracked):  # the run went back: steps from `keep` on undone
            back = ev.backtrack
            backtracks.append(back)
            steps = steps[: back.keep]
            horizon = horizon[: len({s.subgoal for s in steps})]
            failures = [f for f in failures if f.element not in back.elements]
    summary = PlanSummary(
        parts_total=0,
        parts_placed=len(steps),
        planning_seconds=elapsed,
        bound_seconds=bound_seconds(steps),
        construction_seconds=sum(s.duration for s in steps),
        subgoals=len(horizon),
        failures=failures,
        horizon=horizon,
        retries=retries,
        backtracks=backtracks,
    )
    return Plan(
        design_name=header.design_name,
        design_hash=header.design_hash,
        parameters=dict(header.parameters),
        steps=steps,
        summary=summary,
        status="partial",
    )
