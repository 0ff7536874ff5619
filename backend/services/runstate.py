"""What a job's events say about its run beyond the stored steps.

The engine continues a partial plan from more than its steps: ``planner.horizon`` reads the
plan's ``summary.horizon`` (n_h of each solved subgoal), ``summary.failures`` (elements set
aside, and why) and ``summary.retries`` (how often each was tried again). None of that is a
step; all of it is in the events the engine reported (``subgoal_solved``, ``set_aside``,
``retry``), which are stored with the steps in one transaction. Replaying them gives a resumed
run the state the killed one had, and gives a plan without a stored header (a job that failed
or was cancelled part-way) the same summary fields. The stored events are read key by key
and leniently (:mod:`planner.events` names their types and fields): another engine, or another
version of this one, may have written them.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.store import models as m
from planner.events import BACKTRACK, RETRY, SET_ASIDE, SUBGOAL_FAILED, SUBGOAL_SOLVED
from planner.plan import Backtrack

#: Engine events that change the run's state beyond its steps.
RUN_EVENTS = (SUBGOAL_SOLVED, SUBGOAL_FAILED, SET_ASIDE, RETRY, BACKTRACK)


def replay(
    events: Iterable[dict[str, Any]], placed: set[str], subgoals: Sequence[int]
) -> dict[str, Any]:
    """Summary fields of a run from its events, in order: ``horizon``, ``subgoals``,
    ``failures``, ``retries``, ``backtracks`` and ``planning_seconds`` (the subgoals' solve
    time).

    ``placed`` and ``subgoals`` are the stored steps' elements and subgoal indices; a set-aside
    element that was placed later is no failure. A ``retry`` puts its elements back in play
    together with those P_stab set aside because they rested on them (as the engine does); a
    ``backtrack`` (the run went back to place its elements first) puts its elements back in
    play (the steps it undid are no longer stored).
    """
    n_h_of: dict[int, int] = {}
    failures: dict[str, dict[str, Any]] = {}
    retries: dict[str, int] = {}
    backtracks: list[dict[str, Any]] = []
    seconds = 0.0
    for ev in events:
        kind = ev.get("type")
        if kind in (SUBGOAL_SOLVED, SUBGOAL_FAILED):
            seconds += float(ev.get("seconds") or 0.0)
        if kind == SUBGOAL_SOLVED and isinstance(ev.get("subgoal"), int):
            n_h_of[ev["subgoal"]] = int(ev.get("n_h") or 1)
        elif kind == SET_ASIDE:
            for f in ev.get("failures") or ():
                failures[str(f.get("element"))] = f
        elif kind == RETRY:
            again = {str(e) for e in ev.get("elements") or ()}
            for e in sorted(again):
                retries[e] = retries.get(e, 0) + 1
            for e in [e for e, f in failures.items() if e in again or f.get("bound") == "stab"]:
                del failures[e]
        elif kind == BACKTRACK:
            back: dict[str, Any] = {k: ev[k] for k in Backtrack.model_fields if k in ev}
            backtracks.append(back)
            for e in back.get("elements") or ():
                failures.pop(str(e), None)
    horizon = [n_h_of.get(k, 1) for k in sorted(set(subgoals))]
    return {
        "horizon": horizon,
        "subgoals": len(horizon),
        "failures": [f for e, f in failures.items() if e not in placed],
        "retries": retries,
        "backtracks": backtracks,
        "planning_seconds": round(seconds, 6),
    }


def run_state(session: Session, job_id: int, steps: Sequence[str]) -> dict[str, Any]:
    """:func:`replay` of a job's stored events against its stored steps (JSON texts)."""
    texts = session.scalars(
        select(m.JobEvent.data)
        .where(m.JobEvent.job_id == job_id, m.JobEvent.type.in_(RUN_EVENTS))
        .order_by(m.JobEvent.seq)
    ).all()
    parsed = [json.loads(t) for t in steps]
    return replay(
        (json.loads(t) for t in texts),
        {str(st["element"]) for st in parsed},
        [int(st["subgoal"]) for st in parsed],
    )
