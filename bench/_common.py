"""Shared by the engine benchmarks: one planning run, measured; results files; the machine."""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import time
from pathlib import Path
from typing import Any

from planner.design import Design
from planner.plan import Plan
from planner.run import PlannerParams, plan_design

RESULTS = Path(__file__).resolve().parent / "results"


def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    return {
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "load_average": list(os.getloadavg()),
    }


def code_version(root: Path | None = None) -> str | None:
    """The commit the planner ran from ("+changes" when ``planner/`` differs from it); None
    outside a git checkout. ``root``: the checkout (default: the benchmarks' own)."""
    root = root or Path(__file__).resolve().parents[1]

    def git(*args: str) -> str:
        return subprocess.run(
            ["git", "-C", str(root), *args],
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()

    try:
        head = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--porcelain", "--", "planner")
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("+changes" if dirty else "")


def engine_environment() -> str | None:
    """What ``montage plan`` takes from its environment (:mod:`planner.cli`), for a benchmark:
    sets this process's BLAS threads (``MONTAGE_BLAS_THREADS``, ``OPENBLAS_NUM_THREADS``) and
    returns the NLP cache directory ``MONTAGE_NLP_CACHE`` names (None: CasADi's VM)."""
    from planner.cli import blas_threads, nlp_cache
    from planner.nlp.komo import set_blas_threads

    set_blas_threads(blas_threads())
    return nlp_cache()


def run(design: Design, params: dict[str, Any], *, verify: bool = False) -> tuple[Plan, dict]:
    """Plan a design and return the plan with its figures (wall and CPU time per element,
    Table III columns, and, with ``verify``, the replay's violations)."""
    per_subgoal: list[dict[str, Any]] = []
    marks = {"wall": time.perf_counter(), "cpu": time.process_time()}

    def on_event(event: dict[str, Any]) -> None:
        if event["type"] in ("subgoal_solved", "subgoal_failed"):
            now_wall, now_cpu = time.perf_counter(), time.process_time()
            per_subgoal.append(
                {
                    "wall": now_wall - marks["wall"],
                    "cpu": now_cpu - marks["cpu"],
                    "placed": len(event.get("steps", [])),
                    "solved": event["type"] == "subgoal_solved",
                    "n_h": int(event.get("n_h", 0)),
                    "reason": str(event.get("reason", ""))[:400],
                }
            )
            marks["wall"], marks["cpu"] = now_wall, now_cpu

    t0, c0 = time.perf_counter(), time.process_time()
    plan = plan_design(
        design,
        PlannerParams.model_validate(params),
        on_event=on_event,
        compile_dir=engine_environment(),
    )
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    solved = [s for s in per_subgoal if s["solved"] and s["placed"]]
    cpu_per_element = [s["cpu"] / s["placed"] for s in solved]
    figures: dict[str, Any] = {
        **plan_figures(plan),
        "params": params,
        "code": code_version(),
        "elements": len(design.elements),
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "cpu_per_element_median": statistics.median(cpu_per_element) if solved else None,
        "cpu_per_element_p95": _p95(cpu_per_element),
        "subgoals_by_horizon": _by_horizon(per_subgoal),
        "failed_subgoals": [
            {k: s[k] for k in ("n_h", "wall", "cpu", "reason")}
            for s in per_subgoal
            if not s["solved"]
        ],
    }
    if verify:
        figures["verify"] = _verify(plan, design)
    return plan, figures


def _by_horizon(per_subgoal: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Per n_h: subgoals solved and failed, and the wall and CPU seconds each kind took
    (where the time of a run with n_max > 1 goes)."""
    out: dict[str, dict[str, float]] = {}
    for s in per_subgoal:
        row = out.setdefault(
            str(s["n_h"]),
            {
                "solved": 0,
                "failed": 0,
                "solved_wall_s": 0.0,
                "failed_wall_s": 0.0,
                "solved_cpu_s": 0.0,
                "failed_cpu_s": 0.0,
            },
        )
        kind = "solved" if s["solved"] else "failed"
        row[kind] += 1
        row[f"{kind}_wall_s"] += s["wall"]
        row[f"{kind}_cpu_s"] += s["cpu"]
    return out


def plan_figures(plan: Plan) -> dict[str, Any]:
    """A plan's Table III figures, counted from its steps (as the planner's summary counts
    them; a plan rebuilt from a checkpoint carries the steps but not those totals)."""
    s = plan.summary
    seq = [t for step in plan.steps for t in step.timings if t.bound == "seq"]
    return {
        "params": plan.parameters,
        "status": plan.status,
        "elements": s.parts_total,
        "placed": s.parts_placed,
        "wall_seconds": s.planning_seconds,
        "restarts_percent": 100.0 * sum(t.restarts > 0 for t in seq) / max(1, len(seq)),
        "rrt_percent": 100.0 * sum(step.used_rrt for step in plan.steps) / max(1, len(plan.steps)),
        "bound_seconds": s.bound_seconds,
        "subgoals": s.subgoals,
        "horizon": s.horizon,
        "needs_support": len(s.needs_support),
        "failures": [f.model_dump() for f in s.failures],
        "construction_hours": s.construction_seconds / 3600,
    }


def _p95(values: list[float]) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(0.95 * (len(ordered) - 1)))]


def _verify(plan: Plan, design: Design) -> dict[str, Any]:
    try:
        from planner.verify import verify_plan
    except ImportError:
        return {"available": False}
    report = verify_plan(plan, design)
    violations = getattr(report, "violations", ())
    return {
        "available": True,
        "violations": len(violations),
        "first": [
            f"{v.kind} at step {v.step} ({v.element}), t = {v.time:.2f} s: {v.detail}"
            for v in violations[:10]
        ],
    }


def write(name: str, doc: dict[str, Any]) -> Path:
    """Write ``bench/results/NAME.json``."""
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps(doc, indent=1, default=float) + "\n")
    return path
