"""How deep the tools go into the parts they hold (issue 24), per step, on plans with motions.

Plans each design given (samples by name, or a path; ``--max-parts`` plans only the first
parts of the sequence) with motions, then measures every robot shape against the step's
element at every state 0.05 s apart (:func:`planner.grasp_depth.tool_depths`) and writes the
per-step maximum and the planning time to ``bench/results/grasp.json`` (or ``--out``).

    PYTHONPATH=$PWD nice python bench/grasp.py arch-15 wall-40 --out bench/results/grasp.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import RESULTS, code_version, engine_environment, machine

from planner.design import load_design
from planner.grasp_depth import tool_depths
from planner.run import PlannerParams, plan_design

SAMPLES = Path(__file__).resolve().parents[1] / "samples"


def run(name: str, max_parts: int | None) -> dict[str, object]:
    """Plan one design with motions and measure its tools' depths."""
    path = SAMPLES / f"{name}.zip" if not Path(name).exists() else Path(name)
    design = load_design(path)
    placed = [0]

    def on_event(event: dict[str, Any]) -> None:
        if event["type"] == "subgoal_solved":
            placed[0] += len(event.get("steps", []))

    t0 = time.perf_counter()
    plan = plan_design(
        design,
        PlannerParams(),
        on_event=on_event,
        # The first parts only: the run stops (a partial plan) once that many are placed.
        cancel=(lambda: placed[0] >= max_parts) if max_parts else None,
        compile_dir=engine_environment(),
    )
    t_plan = time.perf_counter() - t0
    depths = tool_depths(plan, design)
    worst = max((d.depth for d in depths), default=0.0)
    return {
        "design": name,
        "status": plan.status,
        "placed": len(plan.steps),
        "planning_s": round(t_plan, 1),
        "max_depth_mm": round(worst * 1e3, 2),
        "steps_over_2mm": sum(d.depth > 2e-3 for d in depths),
        "steps": [
            {"order": d.order, "element": d.element, "depth_mm": round(d.depth * 1e3, 2),
             "shape": d.shape, "t": round(d.t, 2)}
            for d in depths
        ],
    }  # fmt: skip


def main() -> None:
    """Plan, measure, write."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("designs", nargs="+")
    ap.add_argument("--max-parts", type=int, default=None)
    ap.add_argument("--out", type=Path, default=RESULTS / "grasp.json")
    args = ap.parse_args()
    rows = []
    for name in args.designs:
        row = run(name, args.max_parts)
        print(
            f"{name}: {row['status']}, {row['placed']} placed in {row['planning_s']} s; "
            f"deepest {row['max_depth_mm']} mm, {row['steps_over_2mm']} steps over 2 mm"
        )
        rows.append(row)
    doc = {"code": code_version(), "machine": machine(), "runs": rows}
    args.out.write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
