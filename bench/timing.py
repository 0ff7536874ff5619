"""The construction-time estimate and the sampled speeds of plans with motions, timed under the
robots' speed and acceleration limits (planner.timing):

    python bench/timing.py [--before DIR --before-commit SHA] [--save-plans DIR]
    python bench/timing.py --designs pavilion-376 --t-total 300 --before DIR …

plans arch-15, wall-40 and ../shared/designs/wall_52 with motions (ψ_neighbors, n_max 1), or
the pavilion's first parts within ``--t-total`` seconds, and writes ``bench/results/timing.json``
(``timing-pavilion.json`` for the pavilion): per design the construction time, the planning's
wall and CPU time, the largest finite-difference joint speed and acceleration as a fraction of
the default fleet's limits, and the fastest carried element (m/s between two samples). ``--before``
reads plans of the same designs made by an earlier commit (``DIR/<name>.json``, as
``montage plan`` writes them) and measures them the same way, against the same limits; where
the two placed different numbers of parts, ``first_n`` compares the construction time of the
parts both placed (the same parts in the same order, on the same paths).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import machine, run, write

from planner import load_design
from planner.design import Design
from planner.geometry import pose_to_matrix
from planner.plan import Plan
from planner.robots.fleet import Fleet, load_fleet

ROOT = Path(__file__).resolve().parents[1]
DESIGNS = {
    "arch-15": ROOT / "samples" / "arch-15.zip",
    "wall-40": ROOT / "samples" / "wall-40.zip",
    "wall_52": ROOT.parents[1] / "shared" / "designs" / "wall_52",
    "pavilion-376": ROOT / "samples" / "pavilion-376.zip",
}


def measure(plan: Plan, design: Design, fleet: Fleet) -> dict[str, Any]:
    """A plan's construction time and its sampled speeds against ``fleet``'s limits."""
    worst_v = worst_a = 0.0
    fastest = {"speed_m_s": 0.0, "element": None, "mass_kg": None}
    masses = {e.id: e.mass for e in design.elements}
    for step in plan.steps:
        for tr in step.trajectories:
            r = fleet.robot(tr.agent)
            t, q = np.asarray(tr.t), np.asarray(tr.q)
            ok = np.diff(t) > 0
            dt, dq = np.diff(t)[ok], np.diff(q, axis=0)[ok]
            v = dq / dt[:, None]
            worst_v = max(worst_v, float(np.max(np.abs(v) / r.limits.velocity)))
            # Each step starts and ends at rest: its first and last segments accelerate from
            # or to standing still, 2 |Δq| / Δt².
            acc = 2 * np.stack([dq[0] / dt[0] ** 2, dq[-1] / dt[-1] ** 2])
            if len(dt) > 1:
                acc = np.concatenate([acc, np.diff(v, axis=0) / ((dt[:-1] + dt[1:]) / 2)[:, None]])
            worst_a = max(worst_a, float(np.max(np.abs(acc) / r.limits.acceleration)))
            for h in step.holding:
                if h.agent != tr.agent:
                    continue
                inside = (t >= h.t_start - 1e-9) & (t <= h.t_end + 1e-9)
                T_tool_element = pose_to_matrix(h.grasp_position, h.grasp_quaternion_wxyz)
                p = np.array([(r.tool_pose(x) @ T_tool_element)[:3, 3] for x in q[inside]])
                if len(p) < 2:
                    continue
                speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t[inside])
                if float(speed.max()) > fastest["speed_m_s"]:
                    fastest = {
                        "speed_m_s": float(speed.max()),
                        "element": step.element,
                        "mass_kg": masses.get(step.element),
                    }
    s = plan.summary
    return {
        "placed": s.parts_placed,
        "of": s.parts_total,
        "construction_seconds": s.construction_seconds,
        "construction_hours": s.construction_seconds / 3600,
        "max_velocity_over_limit": worst_v,
        "max_acceleration_over_limit": worst_a,
        "fastest_carried_element": fastest,
    }


def main() -> int:
    """Run the benchmark and write its results."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--designs", default=",".join(DESIGNS), help="comma-separated names")
    ap.add_argument("--before", type=Path, help="folder of plans made by an earlier commit")
    ap.add_argument("--before-commit", default=None, help="the commit those plans came from")
    ap.add_argument("--save-plans", type=Path, help="write each new plan to DIR/<name>.json")
    ap.add_argument("--t-total", type=float, help="planning budget per design (s)")
    args = ap.parse_args()
    params: dict[str, Any] = {"paths": True}
    if args.t_total:
        params["time_limit_s"] = args.t_total
    results: dict[str, Any] = {}
    for name in args.designs.split(","):
        design = load_design(DESIGNS[name])
        fleet = load_fleet(design)
        plan, figures = run(design, params)
        if args.save_plans:
            args.save_plans.mkdir(parents=True, exist_ok=True)
            (args.save_plans / f"{name}.json").write_text(plan.to_json())
        row: dict[str, Any] = {
            "after": {
                **measure(plan, design, fleet),
                "code": figures["code"],
                "planning_wall_seconds": figures["wall_seconds"],
                "planning_cpu_seconds": figures["cpu_seconds"],
            }
        }
        if args.before and (args.before / f"{name}.json").exists():
            before = Plan.from_json((args.before / f"{name}.json").read_text())
            row["before"] = {**measure(before, design, fleet), "code": args.before_commit}
            n = min(len(plan.steps), len(before.steps))
            if n < max(len(plan.steps), len(before.steps)):
                same = [s.element for s in plan.steps[:n]] == [s.element for s in before.steps[:n]]
                row["first_n"] = {
                    "parts": n,
                    "same_order": same,
                    "before_seconds": sum(s.duration for s in before.steps[:n]),
                    "after_seconds": sum(s.duration for s in plan.steps[:n]),
                }
        results[name] = row
        after = row["after"]
        was = row.get("before", {}).get("construction_hours")
        print(
            f"{name}: {after['construction_hours']:.3f} h"
            + (f" (before {was:.3f} h)" if was is not None else "")
            + f"; speed ≤ {after['max_velocity_over_limit']:.3f}, acceleration ≤ "
            f"{after['max_acceleration_over_limit']:.3f} of the limits"
        )
    doc = {
        "benchmark": "construction time under the robots' speed and acceleration limits",
        "command": "python bench/timing.py " + " ".join(sys.argv[1:]),
        "machine": machine(),
        "limits": "the default fleet's (planner/robots/default_fleet.yaml)",
        "results": results,
    }
    name = "timing-pavilion" if args.designs == "pavilion-376" else "timing"
    print(f"wrote {write(name, doc)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
