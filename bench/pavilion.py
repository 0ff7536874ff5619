"""Whole plans of the pavilion, checked: what `montage plan` made, replayed and judged.

    montage plan samples/pavilion-376.zip --stability neighbors --n-max 1 -o runs/n1.json
    montage plan samples/pavilion-376.zip --stability statics --n-max 1 -o runs/s1.json
    python bench/pavilion.py runs/n1.json runs/s1.json --jobs 2 [--design DESIGN]

writes ``bench/results/pavilion.json``: for every plan the parts placed, its planning time and
time per bound (from the plan's summary), the replay's violations (planner.verify),
whether every partial structure stands by ψ_statics with the temporary supports the plan
calls for (and how many would not stand without them), and the elements that needed support; for
every pair of plans how much their orders differ (Kendall's τ between the orders, and the share
of steps that place a different element).
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from _common import machine, write

from planner import load_design
from planner.plan import Plan
from planner.stability import StaticsModel
from planner.verify import Violation, verify_plan


def _kendall_tau(a: list[str], b: list[str]) -> float | None:
    """Kendall's τ between two orders of the same elements (1: same order, -1: reversed)."""
    common = [e for e in a if e in set(b)]
    if len(common) < 2:
        return None
    rank = {e: i for i, e in enumerate(b)}
    r = [rank[e] for e in common]
    concordant = discordant = 0
    for i, j in itertools.combinations(range(len(r)), 2):
        if r[i] < r[j]:
            concordant += 1
        else:
            discordant += 1
    return (concordant - discordant) / (concordant + discordant)


def _standing(plan: Plan, model: StaticsModel) -> tuple[list[str], list[str], int]:
    """Replays the plan's temporary supports: the parts a step flags as shored are held from
    that step on, until the structure stands without them (as the planner releases them).
    Returns the steps after which the structure does not stand even so, the steps after which
    it would not stand without any support, and how many steps have parts shored."""
    order = [s.element for s in plan.steps]
    held: set[str] = set()
    unstable: list[str] = []
    bare: list[str] = []
    shored = 0
    for k, step in enumerate(plan.steps):
        standing = order[: k + 1]
        held |= set(step.support_parts)
        alone = model.evaluate(standing).stable
        if not alone:
            bare.append(step.element)
        if not alone and (not held or not model.evaluate(standing, held=held).stable):
            unstable.append(step.element)
        if held:
            shored += 1
            if alone:
                held.clear()
    return unstable, bare, shored


def _verify_chunk(path: Path, design_path: str, first: int, last: int) -> list[Any]:
    """Replay steps ``first`` … ``last - 1`` of a plan, the elements of the steps before them
    standing and the agents where the step before left them (planner.verify's continuation);
    the violations' step numbers are the plan's."""
    plan = Plan.from_json(path.read_bytes())
    before = plan.steps[:first]
    cached = None
    if _CACHE[0] is not None:
        # The replay of a chunk depends on its steps, the step before and what stands: the
        # same chunk of a plan that grew since (a run still going) is not replayed again.
        key = hashlib.sha256(
            json.dumps(
                [s.element for s in before]
                + [s.model_dump(mode="json") for s in plan.steps[max(0, first - 1) : last]]
            ).encode()
        ).hexdigest()[:24]
        cached = _CACHE[0] / f"{key}.json"
        if cached.exists():
            return [
                Violation(**{**v, "bodies": tuple(v["bodies"])})
                for v in json.loads(cached.read_text())
            ]
    design = load_design(design_path)
    start = (
        {t.agent: np.asarray(t.q[-1], dtype=float) for t in before[-1].trajectories}
        if before
        else None
    )
    part = plan.model_copy(update={"steps": plan.steps[first:last]})
    report = verify_plan(part, design, placed=[s.element for s in before], start=start)
    out = [replace(v, step=v.step + first) for v in report.violations]
    if cached is not None:
        cached.parent.mkdir(parents=True, exist_ok=True)
        cached.write_text(json.dumps([asdict(v) for v in out]))
    return out


def verify_chunks(path: Path, plan: Plan, design: Any, chunk_steps: int, jobs: int) -> list[Any]:
    """planner.verify over the whole plan, in chunks of ``chunk_steps`` replayed by ``jobs``
    processes at once (0: one piece, in this process). The steps of a plan are independent
    once the elements before them stand and the agents start where the step before ended."""
    n = len(plan.steps)
    if chunk_steps <= 0 or n <= chunk_steps:
        return list(verify_plan(plan, design).violations)
    bounds = [*range(0, n, chunk_steps), n]
    design_path = _DESIGN[0]
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        parts = pool.map(
            _verify_chunk,
            itertools.repeat(path),
            itertools.repeat(design_path),
            bounds[:-1],
            bounds[1:],
        )
        return [v for part in parts for v in part]


#: The design file of the run (set by main; the workers load it themselves).
_DESIGN = ["samples/pavilion-376.zip"]

#: Where replayed chunks are kept (--cache), or None.
_CACHE: list[Path | None] = [None]


def _judge(
    path: Path, design: Any, model: StaticsModel, chunk_steps: int = 0, jobs: int = 1
) -> dict[str, Any]:
    plan = Plan.from_json(path.read_bytes())
    s = plan.summary
    order = [step.element for step in plan.steps]
    t0 = time.perf_counter()
    unstable, bare, shored_steps = _standing(plan, model)
    statics_s = time.perf_counter() - t0
    has_paths = bool(plan.parameters.get("paths", True))
    violations: list[Any] = []
    verify_s = 0.0
    if has_paths:  # without paths a plan has switching configurations only: nothing to replay
        t0 = time.perf_counter()
        violations = verify_chunks(path, plan, design, chunk_steps, jobs)
        verify_s = time.perf_counter() - t0
    # The paths' share per step: the call that found the step's motions (P_full alone, or
    # the RRT branch with its smoothing), and what the failed candidates' paths cost.
    full_s, rrt_s, failed_s = [], [], 0.0
    for step in plan.steps:
        paths = [t for t in step.timings if t.bound in ("full", "rrt")]
        ok = [t for t in paths if t.outcome == "feasible"]
        failed_s += sum(t.seconds for t in paths if t.outcome != "feasible")
        if ok:
            (rrt_s if step.used_rrt else full_s).append(ok[-1].seconds)
    kinds: dict[str, int] = {}
    for v in violations:
        kinds[v.kind] = kinds.get(v.kind, 0) + 1
    return {
        "plan": str(path),
        "params": plan.parameters,
        "paths_seconds_per_step": {
            "full_median": statistics.median(full_s) if full_s else None,
            "full_steps": len(full_s),
            "rrt_branch_median": statistics.median(rrt_s) if rrt_s else None,
            "rrt_steps": len(rrt_s),
            "failed_candidates_total": failed_s,
        },
        "status": plan.status,
        "elements": s.parts_total,
        "placed": s.parts_placed,
        "planning_minutes": s.planning_seconds / 60,
        "bound_minutes": {k: v / 60 for k, v in s.bound_seconds.items()},
        "subgoals": s.subgoals,
        "restarts_percent": s.restarts_percent,
        "rrt_percent": s.rrt_percent,
        "retries": s.retries,
        "failures": [f.model_dump() for f in s.failures],
        "needs_support": list(s.needs_support),
        "construction_hours": s.construction_seconds / 3600,
        "paths": has_paths,
        "verify": None
        if not has_paths
        else {
            "violations": len(violations),
            "by_kind": kinds,
            "first": [
                f"{v.kind} at step {v.step} ({v.element}): {v.detail}" for v in violations[:10]
            ],
            "seconds": verify_s,
        },
        "partial_states_unstable_by_statics": unstable,
        "partial_states_unstable_without_temporary_support": bare,
        "steps_with_parts_shored": shored_steps,
        "statics_check_seconds": statics_s,
        "order": order,
    }


def main() -> int:
    """Judge the plans and write the results."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("plans", nargs="+", type=Path)
    ap.add_argument("--design", default="samples/pavilion-376.zip")
    ap.add_argument("--name", default="pavilion", help="results file: bench/results/NAME.json")
    ap.add_argument("--jobs", type=int, default=1, help="processes replaying at once")
    ap.add_argument(
        "--chunk-steps",
        type=int,
        default=60,
        help="steps per replay chunk (chunks of all plans share the --jobs processes; 0: one)",
    )
    ap.add_argument("--cache", type=Path, help="keep replayed chunks here and reuse them")
    args = ap.parse_args()
    _DESIGN[0] = args.design
    _CACHE[0] = args.cache
    design = load_design(args.design)
    model = StaticsModel.build(design)
    judged = [_judge(p, design, model, args.chunk_steps, args.jobs) for p in args.plans]
    rows = []
    for path, row in zip(args.plans, judged, strict=True):
        rows.append(row)
        print(
            f"{path}: {row['placed']}/{row['elements']} placed in "
            f"{row['planning_minutes']:.1f} min, "
            f"{row['verify']['violations'] if row['verify'] else 'no paths, no'} violations, "
            f"{len(row['partial_states_unstable_by_statics'])} unstable partial states",
            flush=True,
        )
    pairs = []
    for a, b in itertools.combinations(rows, 2):
        n = min(len(a["order"]), len(b["order"]))
        pairs.append(
            {
                "a": a["plan"],
                "b": b["plan"],
                "kendall_tau": _kendall_tau(a["order"], b["order"]),
                "steps_with_a_different_element": sum(
                    x != y for x, y in zip(a["order"][:n], b["order"][:n], strict=True)
                )
                / max(n, 1),
            }
        )
    write(
        args.name,
        {
            "benchmark": "whole pavilion plans, replayed and checked",
            "command": "python bench/pavilion.py " + " ".join(sys.argv[1:]),
            "design": args.design,
            "machine": machine(),
            "plans": rows,
            "order_differences": pairs,
        },
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
