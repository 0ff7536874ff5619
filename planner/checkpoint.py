"""Checkpoints of a planning run: the run's events as JSON lines, and the partial plan in them.

After every solved subgoal the run has emitted its steps (``subgoal_solved``) and, for elements
it had to set aside, their diagnoses (``set_aside``); where it went back, the steps it undid
(``backtrack``). Appending those events to a file (one
JSON object per line, flushed and synced) is enough to resume the run exactly: the partial plan
rebuilt by :func:`partial_plan` carries the placed steps, the horizon history and the failures,
and the horizon loop continues from it with the same seeds.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from planner.plan import Backtrack, Failure, Plan, PlanStep, PlanSummary, bound_seconds


class CheckpointWriter:
    """Appends a run's events to a JSON-lines file, header first."""

    def __init__(self, path: Path, design_name: str, design_hash: str, params: dict[str, Any]):
        """Start (or truncate) the checkpoint file of a run."""
        self.path = path
        header = {
            "type": "header",
            "design_name": design_name,
            "design_hash": design_hash,
            "parameters": params,
        }
        path.write_text(json.dumps(header) + "\n")

    def __call__(self, event: dict[str, Any]) -> None:
        """Record an event that a resume needs (others are skipped)."""
        if event["type"] not in ("subgoal_solved", "set_aside", "retry", "backtrack", "resumed"):
            return
        with self.path.open("a") as fh:
            fh.write(json.dumps(event) + "\n")
            fh.flush()
            os.fsync(fh.fileno())


def read_events(path: Path) -> list[dict[str, Any]]:
    """The events of a checkpoint file; a torn last line (a crash mid-write) is dropped."""
    events = []
    for line in path.read_text().splitlines():
        try:
            events.append(json.loads(line))
        except json.JSONDecodeError:
            break
    return events


def partial_plan(events: Iterable[dict[str, Any]]) -> Plan:
    """The plan a run had made when it wrote these events."""
    header: dict[str, Any] = {}
    steps: list[PlanStep] = []
    horizon: list[int] = []
    failures: list[Failure] = []
    retries: dict[str, int] = {}
    backtracks: list[Backtrack] = []
    elapsed = 0.0
    for e in events:
        elapsed = max(elapsed, float(e.get("elapsed", 0.0)))
        if e["type"] == "header":
            header = e
        elif e["type"] == "subgoal_solved":
            steps += [PlanStep.model_validate(s) for s in e["steps"]]
            horizon.append(int(e["n_h"]))
        elif e["type"] == "set_aside":
            failures += [Failure.model_validate(f) for f in e["failures"]]
        elif e["type"] == "retry":
            again = set(e["elements"])
            for element in again:
                retries[element] = retries.get(element, 0) + 1
            failures = [f for f in failures if f.element not in again and f.bound != "stab"]
        elif e["type"] == "resumed":  # a resumed run's state carried over from its checkpoint
            retries = {str(k): int(v) for k, v in e.get("retries", {}).items()}
            backtracks = [Backtrack.model_validate(b) for b in e.get("backtracks", [])]
        elif e["type"] == "backtrack":  # the run went back: the steps from `keep` on are undone
            back = Backtrack.model_validate({k: e[k] for k in Backtrack.model_fields if k in e})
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
        design_name=header.get("design_name", ""),
        design_hash=header.get("design_hash", ""),
        parameters=header.get("parameters", {}),
        steps=steps,
        summary=summary,
        status="partial",
    )
