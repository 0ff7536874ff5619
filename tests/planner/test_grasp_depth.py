"""Plans with motions whose tools touch the parts they hold and never go into them (issue 24):
every robot shape against the part of its step (and the one it let go of before), at every
state 0.05 s apart, on the exact meshes (planner.grasp_depth)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from planner import load_design
from planner.config import SceneConfig
from planner.grasp_depth import tool_depths
from planner.run import PlannerParams, plan_design

SAMPLES = Path(__file__).resolve().parents[2] / "samples"
TOLERANCE = SceneConfig().grasp_tolerance


@pytest.mark.slow
@pytest.mark.parametrize("name", ["arch-15", "wall-40", "vault-49"])
def test_no_tool_goes_into_the_part_it_holds(name: str) -> None:
    design = load_design(SAMPLES / f"{name}.zip")
    plan = plan_design(design, PlannerParams())
    assert plan.status == "complete" and len(plan.steps) == len(design.elements)
    depths = tool_depths(plan, design)
    assert len(depths) == len(plan.steps)
    worst = max(depths, key=lambda d: d.depth)
    assert worst.depth <= TOLERANCE, worst
    slung = [h for s in plan.steps for h in s.holding if h.by == "sling"]
    if name != "wall-40":  # the arch's and the vault's steep parts hang from the sling
        assert slung
    else:  # the wall's bricks are level: the hook takes each on its top face
        assert not slung


@pytest.mark.slow
def test_the_pavilions_first_parts_are_held_without_going_into_them() -> None:
    design = load_design(SAMPLES / "pavilion-376.zip")
    placed = [0]

    def on_event(event: dict[str, Any]) -> None:
        if event["type"] == "subgoal_solved":
            placed[0] += len(event.get("steps", []))

    plan = plan_design(design, PlannerParams(), on_event=on_event, cancel=lambda: placed[0] >= 30)
    assert len(plan.steps) >= 30
    worst = max(tool_depths(plan, design), key=lambda d: d.depth)
    assert worst.depth <= TOLERANCE, worst
