"""Failure injection, not a planner: the real engine, made to raise on purpose.

The real engine raises only on a bug, so the 'engine error' path (a job that fails with the
engine's message, keeping the steps stored before it) cannot be reached with it on purpose.
This wraps ``planner.run.plan_design`` and raises once it has solved the element named
:data:`TRIGGER`, before that step is reported.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from planner.plan import Plan
from planner.run import plan_design as real_plan_design

#: The element whose solution makes the run raise.
TRIGGER = "raise-error"


def plan_design(
    design: Any,
    params: dict[str, Any],
    *,
    on_event: Callable[[dict[str, Any]], None],
    resume: Plan | None,
    cancel: Callable[[], bool],
) -> Plan:
    """Run the real engine; raise ``RuntimeError`` when it solves :data:`TRIGGER`."""

    def forward(event: dict[str, Any]) -> None:
        if any(st["element"] == TRIGGER for st in event.get("steps", ())):
            raise RuntimeError(f"failure injected on solving {TRIGGER!r}")
        on_event(event)

    return real_plan_design(design, params, on_event=forward, resume=resume, cancel=cancel)
