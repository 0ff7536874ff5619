"""The plan format round-trips through JSON and refuses what it does not define."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from planner.plan import ActionRecord, BoundTiming, Plan, PlanStep, PlanSummary, Trajectory


def _plan() -> Plan:
    step = PlanStep(
        order=0,
        subgoal=0,
        element="a",
        actions=[ActionRecord(action="pick", agent="crane", element="a", t_start=0, t_end=2)],
        trajectories=[Trajectory(agent="crane", t=[0.0, 1.0], q=[[0.0] * 6, [0.1] * 6])],
        psi=-1.0,
        timings=[BoundTiming(bound="seq", seconds=0.02, outcome="feasible")],
    )
    summary = PlanSummary(
        parts_total=1, parts_placed=1, planning_seconds=0.1, construction_seconds=2
    )
    return Plan(design_name="d", design_hash="h", steps=[step], summary=summary)


def test_round_trip() -> None:
    plan = _plan()
    again = Plan.from_json(plan.to_json())
    assert again == plan
    assert again.steps[0].trajectories[0].q[1] == [0.1] * 6


def test_unknown_fields_and_actions_are_refused() -> None:
    text = _plan().to_json().replace('"pick"', '"teleport"')
    with pytest.raises(ValidationError):
        Plan.from_json(text)
    with pytest.raises(ValidationError):
        Plan.model_validate({**_plan().model_dump(), "colour": "red"})
