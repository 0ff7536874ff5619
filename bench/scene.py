"""Benchmark of the collision world's validity query (P_RRT's validity checker).

Run from the repository root::

    python bench/scene.py --design samples/pavilion-376.zip

Writes ``bench/results/scene.json``: microseconds per :meth:`planner.scene.Scene.check` on
random states of both robots over the design's site (each robot's joints uniform within its
limits, the base and the crane's hook within 3 m of the design's footprint), with the first
50, 150 and all elements placed (in file order), with and without an element held by the
mobile robot, for the sampler's ``stop_at_first`` query and the full one (every colliding
pair with its depth). Medians over ``--repeats`` passes of ``--states`` states each.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench._common import RESULTS, machine  # noqa: E402
from planner import load_design  # noqa: E402
from planner.robots import load_fleet  # noqa: E402
from planner.scene import Held, Scene, State  # noqa: E402


def states(scene: Scene, n: int, held: bool, rng: np.random.Generator) -> list[State]:
    """Random states near the design (so that the placed elements are in the way)."""
    boxes = np.stack([scene.element_box(e.id) for e in scene.design.elements])
    lo, hi = boxes[:, 0].min(axis=0) - 3.0, boxes[:, 1].max(axis=0) + 3.0
    out = []
    ids = [e.id for e in scene.design.elements]
    for _ in range(n):
        q = {}
        for r in scene.fleet.robots:
            a, b = r.lower.copy(), r.upper.copy()
            a[:2], b[:2] = np.maximum(a[:2], lo[:2]), np.minimum(b[:2], hi[:2])
            q[r.name] = rng.uniform(a, b)
        h = {}
        if held:
            T = np.eye(4)
            T[:3, 3] = [0.3, 0.0, 0.0]
            h["mobile"] = Held(ids[int(rng.integers(len(ids)))], T)
        out.append(State(q, h))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--design", default="samples/pavilion-376.zip")
    ap.add_argument("--states", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=str(RESULTS / "scene.json"))
    args = ap.parse_args()
    design = load_design(args.design)
    scene = Scene(design, load_fleet(design))
    rng = np.random.default_rng(0)
    ids = [e.id for e in design.elements]
    rows = []
    for count in (50, 150, len(ids)):
        scene.sync(ids[:count])
        for held in (False, True):
            batch = states(scene, args.states, held, rng)
            for first in (True, False):
                runs, valid = [], 0
                for _ in range(args.repeats):
                    t0 = time.perf_counter()
                    valid = sum(scene.check(s, stop_at_first=first).valid for s in batch)
                    runs.append((time.perf_counter() - t0) / len(batch) * 1e6)
                row = {
                    "placed": count,
                    "held": held,
                    "stop_at_first": first,
                    "us_per_check_median": statistics.median(runs),
                    "us_per_check_runs": runs,
                    "valid_share": valid / len(batch),
                }
                rows.append(row)
                print(
                    f"placed {count:4d} held {held!s:5} first {first!s:5}: "
                    f"{row['us_per_check_median']:6.0f} µs, {100 * row['valid_share']:.0f} % valid"
                )
    doc = {"design": args.design, "machine": machine(), "rows": rows}
    Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
