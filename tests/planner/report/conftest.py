"""A small real plan for the report and export tests: four blocks, planned once per session."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import box, obj_bytes

import planner
from planner.design import Design
from planner.plan import Failure, Plan
from planner.run import plan_design

#: Three stacked blocks and one beside them (as the engine's horizon tests).
TOWER = {
    "a": ((0.6, 0.4, 0.3), (0.0, 0.0, 0.15)),
    "b": ((0.6, 0.4, 0.3), (0.0, 0.0, 0.45)),
    "c": ((0.6, 0.4, 0.3), (0.0, 0.0, 0.75)),
    "d": ((0.6, 0.4, 0.3), (1.5, 0.0, 0.15)),
}


def write_tower(root: Path) -> Path:
    """The tower bundle as a folder."""
    (root / "meshes").mkdir(parents=True, exist_ok=True)
    for eid, (size, centre) in TOWER.items():
        (root / "meshes" / f"{eid}.obj").write_bytes(obj_bytes(box(size, centre)))
    doc = {
        "format": "montage.design/1",
        "name": "tower",
        "material": "stone",
        "site": {"ground_z": 0},
        "elements": [{"id": k, "mesh": f"meshes/{k}.obj"} for k in TOWER],
    }
    (root / "design.json").write_text(json.dumps(doc))
    return root


@pytest.fixture(scope="session")
def tower_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tower bundle folder."""
    return write_tower(tmp_path_factory.mktemp("tower"))


@pytest.fixture(scope="session")
def tower(tower_dir: Path) -> Design:
    """The tower, loaded."""
    return planner.load_design(tower_dir)


@pytest.fixture(scope="session")
def tower_plan(tower: Design) -> Plan:
    """The real engine's plan of the tower, switching configurations only (about 2 s)."""
    plan = plan_design(tower, {"paths": False, "t_subgoal": 30})
    assert plan.status == "complete", plan.summary
    return plan


@pytest.fixture(scope="session")
def troubled_plan(tower_plan: Plan) -> Plan:
    """The tower's plan as if ``c`` had needed shoring and ``d`` had not been placed."""
    steps = [
        s.model_copy(
            update={
                "needs_support": True,
                "support_note": "it tips over its edge towards +x",
                "support_parts": ["c"],
            }
        )
        if s.element == "c"
        else s
        for s in tower_plan.steps
        if s.element != "d"
    ]
    failure = Failure(element="d", bound="seq", reason="no handover pose within t_max = 5 s")
    summary = tower_plan.summary.model_copy(
        update={"parts_placed": len(steps), "failures": [failure], "needs_support": ["c"]}
    )
    return tower_plan.model_copy(update={"steps": steps, "summary": summary, "status": "failed"})
