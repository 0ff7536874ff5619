"""Benchmark of the collision world's validity query (P_RRT's validity checker).

Run from the repository root::

    python bench/scene.py --design samples/pavilion-376.zip

Writes ``bench/results/scene.json``: microseconds per :meth:`planner.scene.Scene.check` on
random states of both robots over the design's site (each robot's joints uniform within its
limits, the base and the crane's hook within 3 m of the design's footprint), with the first
50, 150 and all elements placed (in file order), with and without an element held by the
mobile robot, for the sampler's ``stop_at_first`` query and the full one (every colliding
pair with its depth). Medians over ``--repeats`` passes of ``--states`` states each.

``motions``: the same query for whole motions, as OMPL's motion checks in P_RRT make it —
straight joint-space motions of ``--motion-states`` states from a random state (a step of up
to 0.5 per joint), checked state by state with :meth:`~planner.scene.Scene.check` until the
first invalid one, against :meth:`~planner.scene.Scene.first_invalid` on the whole motion in
chunks of :data:`planner.bounds.full.MOTION_CHUNK` states (what P_RRT's motion validator
does), side by side in one run; both must name the same first invalid state.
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
from planner.bounds.full import MOTION_CHUNK  # noqa: E402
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


def one_by_one(scene: Scene, q: dict[str, np.ndarray], held: dict[str, Held]) -> int:
    """The first invalid state of a motion, checked state by state (-1: all valid)."""
    for i in range(len(next(iter(q.values())))):
        if not scene.check(State({a: v[i] for a, v in q.items()}, held), stop_at_first=True).valid:
            return i
    return -1


def batched(scene: Scene, q: dict[str, np.ndarray], held: dict[str, Held]) -> int:
    """The same, in chunks of MOTION_CHUNK states through Scene.first_invalid."""
    m = len(next(iter(q.values())))
    for start in range(0, m, MOTION_CHUNK):
        i = scene.first_invalid({a: v[start : start + MOTION_CHUNK] for a, v in q.items()}, held)
        if i >= 0:
            return start + i
    return -1


def motion_rows(scene: Scene, args: argparse.Namespace, rng: np.random.Generator) -> list[dict]:
    """Per placed count and held: µs per state checked, one by one and batched."""
    ids = [e.id for e in scene.design.elements]
    rows = []
    for count in (50, 150, len(ids)):
        scene.sync(ids[:count])
        for held in (False, True):
            starts = states(scene, args.motions, held, rng)
            motions = []
            for st in starts:
                t = np.linspace(0.0, 1.0, args.motion_states + 1)[1:, None]
                q = {}
                for r in scene.fleet.robots:
                    a = np.asarray(st.q[r.name])
                    b = np.clip(a + rng.uniform(-0.5, 0.5, size=a.shape), r.lower, r.upper)
                    q[r.name] = (1 - t) * a + t * b
                motions.append((q, dict(st.held)))
            firsts = [one_by_one(scene, q, h) for q, h in motions]
            assert firsts == [batched(scene, q, h) for q, h in motions]
            n_states = sum(args.motion_states if f < 0 else f + 1 for f in firsts)
            runs: dict[str, list[float]] = {"one_by_one": [], "batched": []}
            for k in range(args.repeats):
                for name in ("one_by_one", "batched") if k % 2 else ("batched", "one_by_one"):
                    fn = one_by_one if name == "one_by_one" else batched
                    t0 = time.perf_counter()
                    for q, h in motions:
                        fn(scene, q, h)
                    runs[name].append((time.perf_counter() - t0) / n_states * 1e6)
            row = {
                "placed": count,
                "held": held,
                "motions": len(motions),
                "states_per_motion": args.motion_states,
                "valid_share": sum(f < 0 for f in firsts) / len(firsts),
                "us_per_state_one_by_one_median": statistics.median(runs["one_by_one"]),
                "us_per_state_batched_median": statistics.median(runs["batched"]),
                "runs": runs,
            }
            row["speedup"] = (
                row["us_per_state_one_by_one_median"] / row["us_per_state_batched_median"]
            )
            rows.append(row)
            print(
                f"motions: placed {count:4d} held {held!s:5}: one by one "
                f"{row['us_per_state_one_by_one_median']:6.0f} µs/state, batched "
                f"{row['us_per_state_batched_median']:6.0f} µs/state ({row['speedup']:.1f}×), "
                f"{100 * row['valid_share']:.0f} % of the motions valid"
            )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--design", default="samples/pavilion-376.zip")
    ap.add_argument("--states", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--motions", type=int, default=300)
    ap.add_argument("--motion-states", type=int, default=30)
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
    motions = motion_rows(scene, args, rng)
    doc = {
        "design": args.design,
        "command": "python bench/scene.py " + " ".join(sys.argv[1:]),
        "machine": machine(),
        "rows": rows,
        "motions": motions,
    }
    Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
