"""Benchmark of the way-in look-ahead's disassembly (planner/bounds/wayin.py) on a design.

Run from the repository root: ``python bench/wayin.py [DESIGN] [--steps N]``; writes
``bench/results/wayin.json``.

1. The whole structure taken apart (nothing placed): wall time, queries, what is stuck.
2. Its reverse as a construction order, checked: each part has at least ``narrow`` ways in
   with the parts before it standing.
3. The search's pattern along that order: at each of the first N steps, the stuck set with
   the parts so far placed (one look-ahead per step, the answers of the steps before
   remembered as in a run); wall time per step (median, p95) and queries per step.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import machine, write

from planner import load_design
from planner.bounds.wayin import WayIn, WayInConfig
from planner.problem import make_problem

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("design", nargs="?", default=str(ROOT / "samples" / "pavilion-376.zip"))
    ap.add_argument("--steps", type=int, default=120, help="steps of the order looked ahead from")
    ap.add_argument("--name", default="wayin", help="writes bench/results/NAME.json")
    args = ap.parse_args()
    design = load_design(args.design)
    ws = make_problem(design, ()).workspace
    way = WayIn(design, ws.scene, ws.meshes, WayInConfig())
    ids = frozenset(e.id for e in design.elements)
    t0 = time.perf_counter()
    removed, stuck = way.disassemble(frozenset(), ids)
    whole_s, whole_queries = time.perf_counter() - t0, way.queries
    order = removed[::-1]
    ok = sum(way.wide(u, order[:k]) for k, u in enumerate(order))
    per_step, queries, stuck_sizes = [], [], []
    for k in range(1, min(args.steps, len(order)) + 1):
        placed = frozenset(order[:k])
        q, t = way.queries, time.perf_counter()
        stuck_sizes.append(len(way.stuck(placed, ids - placed)))
        per_step.append(time.perf_counter() - t)
        queries.append(way.queries - q)
    p95 = sorted(per_step)[int(0.95 * (len(per_step) - 1))]
    write(
        args.name,
        {
            "benchmark": "way-in disassembly",
            "command": " ".join(["python", "bench/wayin.py", *sys.argv[1:]]),
            "design": args.design,
            "machine": machine(),
            "elements": len(ids),
            "config": dataclasses.asdict(way.config),
            "whole": {
                "seconds": whole_s,
                "queries": whole_queries,
                "stuck": sorted(stuck),
                "reverse_order_wide": f"{ok} of {len(order)}",
            },
            "per_step": {
                "steps": len(per_step),
                "seconds_median": statistics.median(per_step),
                "seconds_p95": p95,
                "queries_median": statistics.median(queries),
                "stuck_max": max(stuck_sizes),
            },
        },
    )
    print(
        f"whole: {whole_s:.1f} s, {whole_queries} queries, {len(stuck)} stuck; reverse order "
        f"wide {ok}/{len(order)}; per step {statistics.median(per_step) * 1e3:.0f} ms median "
        f"(p95 {p95 * 1e3:.0f} ms), {statistics.median(queries)} queries"
    )


if __name__ == "__main__":
    main()
