"""A stand-in for ``planner.run.plan_design`` that keeps its contract, for the job-path tests.

It is not a planner: it places the elements breadth-first over the contact graph from the
supports, ``n_max`` per subgoal, with made-up motions, so that the supervisor, the store, the
stream and the resume logic are tested on real child processes before the engine exists.
It honours the contract the backend relies on: events through ``on_event`` (subgoal_started,
progress, subgoal_solved with its steps, horizon), ``resume`` continued exactly, ``cancel``
polled between subgoals. ``MONTAGE_STANDIN_DELAY`` (seconds per subgoal) slows it down, and
so does a design whose element ids start with ``slow`` (0.25 s more per subgoal); an element
named ``raise-error`` makes it raise when it gets there.
"""

from __future__ import annotations

import os
import time
from collections import deque
from collections.abc import Callable
from typing import Any, Literal

from planner import Design
from planner.plan import (
    ActionRecord,
    BoundTiming,
    Plan,
    PlanStep,
    PlanSummary,
    Trajectory,
)

#: Extra seconds per subgoal for designs with ``slow*`` elements (long enough to interrupt).
SLOW_SECONDS = 0.25


def _order(design: Design) -> list[str]:
    ids = [e.id for e in design.elements]
    seen: set[str] = set()
    order: list[str] = []
    queue = deque(sorted(design.supports))
    while queue or len(order) < len(ids):
        if not queue:
            queue.append(next(i for i in ids if i not in seen))
        eid = queue.popleft()
        if eid in seen:
            continue
        seen.add(eid)
        order.append(eid)
        queue.extend(sorted(n for n in design.neighbors[eid] if n not in seen))
    return order


def _step(order: int, subgoal: int, element: str) -> PlanStep:
    actions = [
        ActionRecord(action="pick", agent="crane", element=element, t_start=0.0, t_end=1.0),
        ActionRecord(action="liftUp", agent="crane", element=element, t_start=1.0, t_end=3.0),
        ActionRecord(action="handover", agent="mobile", element=element, t_start=3.0, t_end=4.0),
        ActionRecord(action="place", agent="mobile", element=element, t_start=4.0, t_end=5.0),
    ]
    crane = Trajectory(agent="crane", t=[0.0, 1.5, 3.0], q=[[0.0] * 6, [0.5] * 6, [1.0] * 6])
    timings = [
        BoundTiming(bound="stab", seconds=0.001, outcome="feasible"),
        BoundTiming(bound="seq", seconds=0.01, outcome="feasible"),
    ]
    return PlanStep(
        order=order,
        subgoal=subgoal,
        element=element,
        actions=actions,
        duration=5.0,
        trajectories=[crane],
        psi=-1.0,
        stable=True,
        timings=timings,
    )


def plan_design(
    design: Design,
    params: dict[str, Any],
    *,
    on_event: Callable[[dict[str, Any]], None],
    resume: Plan | None,
    cancel: Callable[[], bool],
) -> Plan:
    """Plan ``design`` the stand-in way (see the module docstring)."""
    delay = float(os.environ.get("MONTAGE_STANDIN_DELAY", "0.01"))
    if any(e.id.startswith("slow") for e in design.elements):
        delay += SLOW_SECONDS
    n_h = int(params.get("n_max", 1))
    start = time.monotonic()
    steps = list(resume.steps) if resume else []
    placed = {st.element for st in steps}
    subgoal = steps[-1].subgoal + 1 if steps else 0
    todo = [e for e in _order(design) if e not in placed]
    status: Literal["complete", "cancelled"] = "complete"
    on_event({"type": "horizon", "n_h": n_h, "subgoal": subgoal})
    for i in range(0, len(todo), n_h):
        if cancel():
            status = "cancelled"
            break
        chunk = todo[i : i + n_h]
        on_event({"type": "subgoal_started", "subgoal": subgoal, "n_h": n_h})
        for k in range(3):
            time.sleep(delay / 3)
            on_event({"type": "progress", "subgoal": subgoal, "stage": k})
        if "raise-error" in chunk:
            raise RuntimeError("the stand-in engine was asked to fail at 'raise-error'")
        new = [_step(len(steps) + j, subgoal, e) for j, e in enumerate(chunk)]
        steps.extend(new)
        on_event(
            {
                "type": "subgoal_solved",
                "subgoal": subgoal,
                "placed": len(steps),
                "steps": [st.model_dump(mode="json") for st in new],
            }
        )
        subgoal += 1
    summary = PlanSummary(
        parts_total=len(design.elements),
        parts_placed=len(steps),
        planning_seconds=time.monotonic() - start,
        construction_seconds=sum(st.duration for st in steps),
        subgoals=subgoal,
        horizon=[n_h] * subgoal,
    )
    return Plan(
        design_name=design.name,
        design_hash=design.content_hash,
        parameters=params,
        robots={"crane": {"joint_names": [f"q{i}" for i in range(6)]}},
        steps=steps,
        summary=summary,
        status=status,
    )
