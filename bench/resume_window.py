"""A window of a planning run, replayed by another version of the planner: resume a saved plan
from its first K steps and plan the next N parts, with the plan's own parameters.

Where a change bears on one stretch of a whole run (the crown of the pavilion, a part that
has no pose left), this measures it in a fraction of the run's time, and side by side: run it
from each checkout at once, one core each, with the same plan and K (``PYTHONPATH`` selects
the planner; each row records the commit it ran from). The window starts with nothing set
aside and the run's backtracks before step K kept.

    PYTHONPATH=CHECKOUT python bench/resume_window.py PLAN --keep 258 --parts 40 --name NAME

appends a row to ``bench/results/NAME.json``: wall and CPU time from the first subgoal to the
N-th part (the look-ahead's first disassembly before it counted apart), subgoals
solved and failed (and the time the failed ones took), and which parts the failures named.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

from _common import RESULTS, code_version, engine_environment, machine, write

import planner
from planner import load_design
from planner.plan import Plan
from planner.run import plan_design


def window(plan: Plan, keep: int) -> Plan:
    """The plan as it stood after its first ``keep`` steps (a checkpoint to resume from)."""
    summary = plan.summary.model_copy(
        update={
            "failures": [],
            "retries": {},
            "backtracks": [b for b in plan.summary.backtracks if b.keep < keep],
            "parts_placed": keep,
        }
    )
    return plan.model_copy(
        update={"steps": plan.steps[:keep], "summary": summary, "status": "partial"}
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("plan", type=Path)
    ap.add_argument("--design", default="samples/pavilion-376.zip")
    ap.add_argument("--keep", type=int, required=True, help="resume after this many steps")
    ap.add_argument("--parts", type=int, default=40, help="stop when this many more are placed")
    ap.add_argument("--name", default="resume_window")
    args = ap.parse_args()
    plan = Plan.model_validate_json(args.plan.read_text())
    design = load_design(args.design)
    start = window(plan, args.keep)
    target = min(len(design.elements), args.keep + args.parts)
    state: dict[str, Any] = {"placed": args.keep, "solved": 0, "failed": 0, "failed_wall": 0.0}
    named: Counter[str] = Counter()
    t0, c0 = time.perf_counter(), time.process_time()
    mark = {"t0": t0, "c0": c0}

    def on_event(event: dict[str, Any]) -> None:
        now = time.perf_counter()
        if event["type"] == "subgoal_started" and "warm_up" not in state:
            # The look-ahead's first disassembly of what is left comes before: the same for
            # every version, and not the window's.
            state["warm_up"] = now - t0
            mark["t0"], mark["c0"] = now, time.process_time()
        if event["type"] == "subgoal_solved":
            state["solved"] += 1
            state["placed"] = event["parts_placed"]
        elif event["type"] == "subgoal_failed":
            state["failed"] += 1
            state["failed_wall"] += float(event["seconds"])
            named.update({str(event.get("reason", "")).split(":")[0]})
        elif event["type"] == "backtrack":
            state["placed"] = event.get("parts_placed", state["placed"])
        if state["placed"] >= target and "wall" not in state:
            state["wall"] = now - mark["t0"]
            state["cpu"] = time.process_time() - mark["c0"]

    out = plan_design(
        design,
        plan.parameters,
        on_event=on_event,
        resume=start,
        cancel=lambda: "wall" in state,
        compile_dir=engine_environment(),
    )
    row = {
        "code": code_version(Path(planner.__file__).resolve().parents[1]),
        "plan": str(args.plan),
        "keep": args.keep,
        "parts": target - args.keep,
        "reached": "wall" in state,
        "placed": len(out.steps),
        "warm_up_seconds": state.get("warm_up"),
        "wall_seconds": state.get("wall", time.perf_counter() - mark["t0"]),
        "cpu_seconds": state.get("cpu", time.process_time() - mark["c0"]),
        "subgoals_solved": state["solved"],
        "subgoals_failed": state["failed"],
        "failed_wall_seconds": state["failed_wall"],
        "failures_named": dict(named.most_common()),
        "backtracks": len(out.summary.backtracks) - len(start.summary.backtracks),
        "params": plan.parameters,
        "machine": machine(),
    }
    path = RESULTS / f"{args.name}.json"
    rows = json.loads(path.read_text())["runs"] if path.exists() else []
    doc = {
        "benchmark": "a window of a run, resumed",
        "command": " ".join(sys.argv),
        "runs": [*rows, row],
    }
    write(args.name, doc)
    print(json.dumps({k: v for k, v in row.items() if k not in ("params", "machine")}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
