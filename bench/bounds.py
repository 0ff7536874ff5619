"""Benchmark of P_pose and P_seq (paper §III-B, §IV-E) over a whole design, element by element.

Run from the repository root: ``python bench/bounds.py [--design PATH] [--limit N]``; it can
run in the background (progress goes to the log, the results file is rewritten every few
elements). Writes ``bench/results/bounds.json``.

The design is ``samples/pavilion-376.zip`` when it exists, else ``shared/designs/wall_52``.
Elements are taken in build order by height (lowest first; ties by x, then y), or with
``--order-from PLAN.json`` in the order of a plan ``montage plan`` made (an order in which
every part had a way in and every partial structure stood; by height, the pavilion's last
part is shut in by the others). For each, one
subgoal with a single-element skeleton (pick, liftUp, handover, place): the elements before
it are placed (obstacles), the agents start where the previous solved subgoal ended (warm
start), or from home when that configuration collides with elements placed since (elements
whose own P_seq failed still count as placed, as the issue asks).
P_pose runs first; P_seq is warm-started from P_pose's final configuration, as in the
hierarchy (5). Every P_seq solution is then replayed independently in the collision world
(coal, at every switch, limits included): the figures count a solution only if that replay
accepts it.

Reported: wall and CPU time per element of each bound (median, p95, max), the restart rate
(share of feasible solves that needed a restart, Table III's "Restarts"), the success rate,
and the first solve of each shape separately (it includes compiling the NLP).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planner import load_design  # noqa: E402
from planner.bounds import BoundResult, pose_bound, seq_bound  # noqa: E402
from planner.config import NlpConfig, PlannerConfig  # noqa: E402
from planner.deadline import Deadline  # noqa: E402
from planner.design import Design  # noqa: E402
from planner.problem import BoundProblem, make_problem  # noqa: E402
from planner.scene import Held, State  # noqa: E402

log = logging.getLogger("bench.bounds")

PAVILION = ROOT / "samples" / "pavilion-376.zip"
WALL = ROOT.parent / "shared" / "designs" / "wall_52"


def build_order(design: Design) -> list[str]:
    """Element ids lowest first (bounding-box bottom to the cm), then by x, then y."""
    return [
        e.id
        for e in sorted(
            design.elements,
            key=lambda e: (
                round(float(e.aabb_world[0, 2]), 2),
                float(e.com_world[0]),
                float(e.com_world[1]),
            ),
        )
    ]


def plan_order(path: Path) -> list[str]:
    """The elements in the order of a plan's steps."""
    steps = json.loads(path.read_text())["steps"]
    return [st["element"] for st in sorted(steps, key=lambda st: st["order"])]


def element_problem(
    design: Design, order: list[str], i: int, workspace: Any, start: dict[str, np.ndarray]
) -> tuple[BoundProblem, bool]:
    """The single-element subgoal of ``order[i]`` with the elements before it placed, the
    agents at ``start``; True when that start collides with them and home is used instead."""
    problem = make_problem(design, [order[i]], order[:i], workspace=workspace, start=start)
    problem.scene.sync(problem.placed)
    if problem.scene.check(State(start), stop_at_first=True).valid:
        return problem, False
    # The last solved subgoal's end is now inside elements placed after it (their own P_seq
    # failed, yet they count as placed): the robots start from home instead.
    home = problem.fleet.home()
    return make_problem(design, [order[i]], order[:i], workspace=workspace, start=home), True


def replay(problem: BoundProblem, result: BoundResult) -> str:
    """Check a P_seq solution independently at every switch; '' when coal accepts it."""
    assert result.configurations is not None
    scene = problem.scene
    scene.sync(problem.placed)
    eid = problem.skeleton.elements[0]
    holders = {1: ("crane",), 2: ("crane",), 3: ("crane", "mobile"), 4: ("mobile",)}
    for k in range(1, 5):
        q = {name: v[k] for name, v in result.configurations.items()}
        held = {}
        for role in holders[k]:
            robot = problem.fleet.crane if role == "crane" else problem.fleet.mobile
            T_e = result.element_poses[eid][k - 1]
            held[robot.name] = Held(eid, np.linalg.solve(robot.tool_pose(q[robot.name]), T_e))
        v = scene.check(State(q, held))
        if not v.valid:
            return f"switch {k}: {v.reason}"
    T_e = result.element_poses[eid][3]
    err = float(np.abs(T_e - problem.design.element(eid).T_world_element).max())
    if err > 1e-4:
        return f"placed {err:.2e} off the target"
    return ""


def pose_hint(problem: BoundProblem, pose: BoundResult) -> dict[str, Any] | None:
    """P_pose's final mobile configuration as P_seq's hint (the hierarchy (5)), or None."""
    if not pose.feasible or pose.configurations is None:
        return None
    return {problem.fleet.mobile.name: pose.configurations[problem.fleet.mobile.name][-1]}


def stats(values: list[float]) -> dict[str, float | None]:
    """Median, p95, max and mean of a list (None when empty), in seconds."""
    if not values:
        return {"median": None, "p95": None, "max": None, "mean": None}
    a = np.asarray(values)
    return {
        "median": float(np.median(a)),
        "p95": float(np.percentile(a, 95)),
        "max": float(a.max()),
        "mean": float(a.mean()),
    }


def summary(records: list[dict[str, Any]]) -> dict[str, Any]:
    """The figures of the run so far."""
    out: dict[str, Any] = {}
    for bound in ("pose", "seq"):
        rows = [r[bound] for r in records if r.get(bound)]
        warm = [r for r in rows if not r["first_of_shape"]]
        feasible = [r for r in rows if r["status"] == "feasible" and r.get("replay", "") == ""]
        solved = [r for r in rows if r["status"] == "feasible"]
        out[bound] = {
            "elements": len(rows),
            "success_rate": len(feasible) / len(rows) if rows else None,
            "restart_rate": (sum(1 for r in solved if r["restarts"] > 0) / len(solved))
            if solved
            else None,
            "restarts_total": int(sum(r["restarts"] for r in rows)),
            "wall_s": stats([r["wall_s"] for r in warm]),
            "cpu_s": stats([r["cpu_s"] for r in warm]),
            "ipopt_iterations": stats([float(r["iterations"]) for r in warm]),
            "wall_s_feasible": stats([r["wall_s"] for r in warm if r["status"] == "feasible"]),
            "first_solve_wall_s": [r["wall_s"] for r in rows if r["first_of_shape"]],
            "statuses": {
                s: sum(1 for r in rows if r["status"] == s)
                for s in ("feasible", "infeasible", "timeout")
            },
        }
    seq = [r for r in records if r.get("seq")]
    out["pose_plus_seq_wall_s"] = stats(
        [r["pose"]["wall_s"] + r["seq"]["wall_s"] for r in seq if not r["seq"]["first_of_shape"]]
    )
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns a process exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--design", type=Path, default=PAVILION if PAVILION.exists() else WALL)
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "bounds.json")
    parser.add_argument("--limit", type=int, default=0, help="only the first N elements")
    parser.add_argument(
        "--compile-dir",
        default=str(Path.home() / ".cache" / "montage" / "nlp"),
        help="where compiled NLPs are cached ('' to run in CasADi's virtual machine)",
    )
    parser.add_argument(
        "--order-from", type=Path, help="take the elements in this plan's order (montage.plan/1)"
    )
    parser.add_argument("--verbose", action="store_true", help="log every failed attempt")
    parser.add_argument(
        "--nlp", default="{}", help="NlpConfig fields as JSON, e.g. '{\"margin\": 0.03}'"
    )
    parser.add_argument(
        "--restarts",
        default="{}",
        help="RestartConfig fields for P_pose and P_seq as JSON, e.g. "
        '\'{"sample_region": "square"}\'',
    )
    args = parser.parse_args(argv)
    from planner.cli import blas_threads
    from planner.nlp.komo import set_blas_threads

    set_blas_threads(blas_threads())  # as montage plan does; the NLP cache is --compile-dir
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    if args.verbose:
        logging.getLogger("planner.bounds").setLevel(logging.DEBUG)

    t_load = time.perf_counter()
    design = load_design(args.design)
    load_s = time.perf_counter() - t_load
    nlp = NlpConfig(compile_dir=args.compile_dir or None, **json.loads(args.nlp))
    restarts = json.loads(args.restarts)
    base = PlannerConfig()
    config = PlannerConfig(
        nlp=nlp,
        pose=dataclasses.replace(base.pose, **restarts),
        seq=dataclasses.replace(base.seq, **restarts),
    )
    order = plan_order(args.order_from) if args.order_from else build_order(design)
    if args.limit:
        order = order[: args.limit]
    problem = make_problem(design, [order[0]], [])
    log.info("%s: %d elements, loaded in %.1f s", design.name, len(design.elements), load_s)
    records: list[dict[str, Any]] = []
    start = problem.fleet.home()
    seen_shapes: set[str] = set()
    t_run = time.perf_counter()
    for i, eid in enumerate(order):
        problem, reset = element_problem(design, order, i, problem.workspace, start)
        start = dict(problem.start)
        rec_note = "start reset to home" if reset else ""
        rec: dict[str, Any] = {"index": i, "element": eid, "note": rec_note}
        pose = pose_bound(problem, config, Deadline.never())
        rec["pose"] = _record(pose, "pose" not in seen_shapes)
        seen_shapes.add("pose")
        hint = pose_hint(problem, pose)
        seq = seq_bound(problem.with_hint(hint), config, Deadline.never())
        rec["seq"] = _record(seq, "seq" not in seen_shapes)
        seen_shapes.add("seq")
        if seq.feasible:
            rec["seq"]["replay"] = replay(problem, seq)
            if rec["seq"]["replay"] == "":
                final = seq.final_configuration()
                assert final is not None
                start = final
        records.append(rec)
        log.info(
            "%d/%d %s: pose %s %.0f ms (%d restarts), seq %s %.0f ms (%d restarts)%s",
            i + 1,
            len(order),
            eid,
            pose.status.value,
            pose.wall_time * 1e3,
            pose.restarts,
            seq.status.value,
            seq.wall_time * 1e3,
            seq.restarts,
            "" if seq.feasible else f": {seq.reason}",
        )
        if (i + 1) % 10 == 0 or i + 1 == len(order):
            _write(args.out, design, args, config, records, load_s, time.perf_counter() - t_run)
    _write(args.out, design, args, config, records, load_s, time.perf_counter() - t_run)
    s = summary(records)
    log.info(
        "P_seq median %.1f ms, success %.3f",
        (s["seq"]["wall_s"]["median"] or 0) * 1e3,
        s["seq"]["success_rate"] or 0,
    )
    return 0


def _record(r: BoundResult, first: bool) -> dict[str, Any]:
    return {
        "status": r.status.value,
        "wall_s": r.wall_time,
        "cpu_s": r.cpu_time,
        "attempts": r.attempts,
        "iterations": r.iterations,
        "restarts": r.restarts,
        "cost": None if not np.isfinite(r.cost) else r.cost,
        "reason": r.reason,
        "first_of_shape": first,
    }


def _write(
    out: Path,
    design: Design,
    args: argparse.Namespace,
    config: PlannerConfig,
    records: list[dict[str, Any]],
    load_s: float,
    run_s: float,
) -> None:
    doc = {
        "benchmark": "bounds",
        "design": {"name": design.name, "path": str(args.design), "elements": len(design.elements)},
        "order": (
            f"the order of the plan {args.order_from}"
            if args.order_from
            else "build order by height (bounding-box bottom, then x, then y)"
        ),
        "skeleton": "one element per subgoal: pick, liftUp, handover, place",
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average_at_end": os.getloadavg(),
        },
        "config": {
            "compile_dir": config.nlp.compile_dir,
            "pose_t_max_s": config.pose.t_max,
            "seq_t_max_s": config.seq.t_max,
            "obstacle_slots": config.nlp.obstacle_slots,
            "element_slots": config.nlp.element_slots,
            "smooth_k": config.nlp.smooth_k,
            "margin_m": config.nlp.margin,
            "sample_region": config.seq.sample_region,
        },
        "load_s": load_s,
        "run_s": run_s,
        "summary": summary(records),
        "elements": records,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(out)


if __name__ == "__main__":
    raise SystemExit(main())
