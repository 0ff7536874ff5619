"""The independent replay (planner.verify) timed on saved plans with motions:

    python bench/verify.py PAVILION.json [--design DESIGN] [--also PLAN DESIGN ...]

writes ``bench/results/verify.json``: for each plan its steps, the states and exact (coal)
queries, the replay's CPU and wall time (one process, one core), the time of the glTF check
(with ``--gltf``: the export written by ``montage export`` and read back), and the violations
by kind with the steps they fall in and their largest depth. The pavilion's replay is the
figure to keep under 60 s of CPU.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import code_version, machine, write

from planner import load_design
from planner.export import write_gltf
from planner.plan import Plan
from planner.verify import verify_plan

REPO = Path(__file__).resolve().parents[1]


def replay(plan_path: Path, design_path: Path, gltf: bool) -> dict[str, Any]:
    """One plan, replayed; with ``gltf`` again with its glTF export."""
    plan = Plan.from_json(plan_path.read_bytes())
    design = load_design(design_path)
    cpu, wall = time.process_time(), time.perf_counter()
    report = verify_plan(plan, design)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    with_export, g_cpu = report, None
    if gltf:
        with tempfile.TemporaryDirectory() as tmp:
            glb = write_gltf(plan, design, Path(tmp) / "plan.glb")
            g_cpu = time.process_time()
            with_export = verify_plan(plan, design, gltf=glb)
            g_cpu = round(time.process_time() - g_cpu, 2)
    kinds: dict[str, dict[str, Any]] = defaultdict(lambda: {"count": 0, "steps": set(), "max": 0.0})
    for v in with_export.violations:
        k = kinds[v.kind]
        k["count"] += 1
        k["steps"].add(v.step)
        k["max"] = max(k["max"], v.depth)
    return {
        "plan": str(plan_path),
        "design": str(design_path),
        "status": plan.status,
        "steps": report.steps,
        "states": report.states,
        "exact_checks": report.exact_checks,
        "cpu_s": round(cpu, 2),
        "wall_s": round(wall, 2),
        "cpu_s_with_gltf_check": g_cpu,
        "violations": len(with_export.violations),
        "by_kind": {
            kind: {"count": k["count"], "steps": len(k["steps"]), "largest": round(k["max"], 4)}
            for kind, k in sorted(kinds.items())
        },
        "first": [
            f"step {v.step} ({v.element}) t={v.time:.2f}s {v.kind}: {v.detail}"
            for v in with_export.violations[:5]
        ],
        "notes": list(report.notes),
    }


def main() -> int:
    """Replay the plans and write the results."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("plan", type=Path, help="a pavilion plan with motions")
    ap.add_argument("--design", type=Path, default=REPO / "samples" / "pavilion-376.zip")
    ap.add_argument(
        "--also",
        nargs=2,
        action="append",
        default=[],
        metavar=("PLAN", "DESIGN"),
        help="another plan and its design to replay",
    )
    ap.add_argument("--gltf", action="store_true", help="also export and check each glTF")
    args = ap.parse_args()
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    runs = [replay(args.plan, args.design, args.gltf)]
    runs += [replay(Path(p), Path(d), args.gltf) for p, d in args.also]
    doc = {
        "benchmark": "the independent replay (planner.verify) of plans with motions",
        "command": "python bench/verify.py " + " ".join(sys.argv[1:]),
        "code": code_version(),
        "machine": machine(),
        "runs": runs,
    }
    path = write("verify", doc)
    for r in runs:
        print(
            f"{r['plan']}: {r['steps']} steps, {r['states']} states, {r['cpu_s']} s CPU "
            f"({r['wall_s']} s wall), {r['violations']} violations {r['by_kind']}"
        )
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
