"""Benchmark of the way-in look-ahead's disassembly (planner/bounds/wayin.py) on a design.

Run from the repository root: ``python bench/wayin.py [DESIGN] [--steps N]``; writes
``bench/results/wayin.json``.

1. The whole structure taken apart (nothing placed): wall time, queries, what is stuck.
2. Its reverse as a construction order, checked: each part has at least ``narrow`` ways in
   with the parts before it standing.
3. The search's pattern along two orders — that one, and the growth order of
   ``bench/stability.py`` (supports first, then breadth first over the contacts, lowest first:
   an order that knows nothing of the ways in) — at each of the first N steps, the stuck set
   with the parts so far placed (the verdicts of the steps before kept, as in a run): wall
   time per step (median, p95), queries per step, the largest stuck set.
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
from stability import build_order

from planner import load_design
from planner.bounds.wayin import WayIn
from planner.config import WayInConfig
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
    done = way.disassemble(frozenset(), ids)
    assert done is not None  # no deadline
    removed, stuck = done
    whole_s, whole_queries = time.perf_counter() - t0, way.queries
    order = removed[::-1]
    ok = sum(way.wide(u, order[:k]) for k, u in enumerate(order))
    orders = {"reverse disassembly": order, "growth": build_order(design)}
    steps = {name: along(way, ids, o, args.steps) for name, o in orders.items()}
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
            "per_step": steps,
        },
    )
    print(f"whole: {whole_s:.1f} s, {whole_queries} queries, {len(stuck)} stuck; reverse wide {ok}")
    for name, r in steps.items():
        print(
            f"{name}: {r['seconds_median'] * 1e3:.0f} ms median per step, p95 "
            f"{r['seconds_p95'] * 1e3:.0f} ms, {r['queries_median']} queries, "
            f"stuck ≤ {r['stuck_max']}"
        )


def along(way: WayIn, ids: frozenset[str], order: list[str], n: int) -> dict[str, float]:
    """The look-ahead's disassembly at each of the first ``n`` steps of ``order``."""
    per_step, queries, sizes = [], [], []
    for k in range(1, min(n, len(order)) + 1):
        placed = frozenset(order[:k])
        q, t = way.queries, time.perf_counter()
        sizes.append(len(way.stuck(placed, ids - placed) or ()))
        per_step.append(time.perf_counter() - t)
        queries.append(way.queries - q)
    return {
        "steps": len(per_step),
        "seconds_median": statistics.median(per_step),
        "seconds_p95": sorted(per_step)[int(0.95 * (len(per_step) - 1))],
        "queries_median": statistics.median(queries),
        "stuck_max": max(sizes),
    }


if __name__ == "__main__":
    main()
