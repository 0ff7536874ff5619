"""Benchmark of the path bounds (paper §IV-D, §IV-F): P_full, the P_RRT fallback and smoothing.

Run from the repository root::

    python bench/paths.py --design samples/pavilion-376.zip --count 50

(in the background with nohup: progress goes to the log, the results file is rewritten after
every element). Writes ``bench/results/paths.json`` and the plan it made
(``bench/results/paths-plan.json``, replayable with ``montage verify``).

The first ``--count`` elements are taken in an order that grows from the supports along the
contact graph: the support nearest the stock area first, then always the lowest (bounding-box
bottom, to 10 cm; then nearest to that first support) of the elements that touch one already
taken. One element per subgoal (skeleton pick → liftUp → handover → place), the elements
before it placed (obstacles), the agents starting where the previous subgoal ended. Per
subgoal: P_pose (its final configuration warm-starts P_seq, as in the hierarchy (5)), P_seq,
then the paths in the order of §IV-F (:func:`planner.paths.plan_paths`) — when they fail, one
path restart as in the planner (P_seq again from a sampled mobile base, and its paths) — and
the subgoal's plan step replayed by :func:`planner.verify.verify_plan` with the exact meshes.

Reported per element: the branch that produced the path (``full``/``rrt``), wall and CPU time of
each bound, IPOPT iterations, P_seq's restarts, how each phase was solved, and the replay's
verdict; summary: medians and p95, RRT %, restart %, success and verification counts.
"""

from __future__ import annotations

import argparse
import heapq
import json
import logging
import os
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bounds import pose_hint  # noqa: E402

from planner import load_design  # noqa: E402
from planner.bounds import pose_bound, seq_bound  # noqa: E402
from planner.config import (  # noqa: E402
    FullConfig,
    NlpConfig,
    PathsConfig,
    PlannerConfig,
)
from planner.deadline import Deadline  # noqa: E402
from planner.design import Design  # noqa: E402
from planner.paths import make_plan, plan_paths, to_plan_steps  # noqa: E402
from planner.problem import make_problem  # noqa: E402
from planner.search import path_restart_config  # noqa: E402
from planner.verify import verify_plan  # noqa: E402

log = logging.getLogger("bench.paths")


def growth_order(design: Design) -> list[str]:
    """Element ids growing from the supports along the contact graph (see the module doc)."""
    stock = np.asarray(design.site.stock_center[:2], dtype=float)
    supports = sorted(
        design.supports,
        key=lambda i: (float(np.linalg.norm(design.element(i).com_world[:2] - stock)), i),
    )
    if not supports:
        return [e.id for e in design.elements]
    first = design.element(supports[0]).com_world[:2]

    def key(eid: str) -> tuple[float, float, str]:
        e = design.element(eid)
        return (
            round(float(e.aabb_world[0, 2]), 1),
            float(np.linalg.norm(e.com_world[:2] - first)),
            eid,
        )

    order: list[str] = []
    seen = {supports[0]}
    heap = [(key(supports[0]), supports[0])]
    while heap:
        _, eid = heapq.heappop(heap)
        order.append(eid)
        for n in design.neighbors[eid]:
            if n not in seen:
                seen.add(n)
                heapq.heappush(heap, (key(n), n))
    return order + [e.id for e in design.elements if e.id not in seen]


def stats(values: list[float]) -> dict[str, float | None]:
    """Median, p95, max and mean (None when empty)."""
    if not values:
        return {"n": 0, "median": None, "p95": None, "max": None, "mean": None}
    a = np.asarray(values, dtype=float)
    return {
        "n": len(a),
        "median": float(np.median(a)),
        "p95": float(np.percentile(a, 95)),
        "max": float(a.max()),
        "mean": float(a.mean()),
    }


def summary(records: list[dict[str, Any]]) -> dict[str, Any]:
    """The figures of the run so far."""
    solved = [r for r in records if r.get("paths", {}).get("status") == "feasible"]
    rrt = [r for r in solved if r["paths"]["branch"] == "rrt"]
    full_rows = [r["paths"]["full"] for r in records if r.get("paths")]
    verified = [r for r in solved if r.get("verify", {}).get("ok")]
    return {
        "elements": len(records),
        "seq_feasible": sum(1 for r in records if r["seq"]["status"] == "feasible"),
        "paths_feasible": len(solved),
        "verified_zero_violations": len(verified),
        "path_restarts": sum(r.get("path_restarts", 0) for r in records),
        "rrt_percent": 100.0 * len(rrt) / len(solved) if solved else None,
        "restart_percent": 100.0 * sum(1 for r in solved if r["seq"]["restarts"] > 0) / len(solved)
        if solved
        else None,
        "full_wall_s": stats([f["wall_s"] for f in full_rows]),
        "full_cpu_s": stats([f["cpu_s"] for f in full_rows]),
        "full_iterations": stats([float(f["iterations"]) for f in full_rows]),
        "rrt_wall_s_where_needed": stats([r["paths"]["rrt"]["wall_s"] for r in rrt]),
        "smooth_wall_s_where_needed": stats(
            [r["paths"]["smooth"]["wall_s"] for r in rrt if r["paths"].get("smooth")]
        ),
        "paths_wall_s": stats([r["paths"]["wall_s"] for r in solved]),
        "seq_wall_s": stats([r["seq"]["wall_s"] for r in records]),
        "verify_wall_s": stats([r["verify"]["wall_s"] for r in solved if r.get("verify")]),
        "phase_methods": {
            m: sum(1 for r in solved for x in r["paths"]["methods"] if x == m)
            for m in ("line", "nlp", "smooth", "rrt")
        },
    }


def _bound(r: Any) -> dict[str, Any]:
    return {
        "status": r.status.value,
        "wall_s": r.wall_time,
        "cpu_s": r.cpu_time,
        "iterations": r.iterations,
        "restarts": r.restarts,
        "reason": r.reason,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns a process exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--design", type=Path, default=ROOT / "samples" / "pavilion-376.zip")
    parser.add_argument("--count", type=int, default=50, help="elements to place")
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "paths.json")
    parser.add_argument(
        "--compile-dir", default="", help="compile P_seq's NLP to C there ('' = CasADi's VM)"
    )
    parser.add_argument(
        "--paths-compile-dir",
        default="",
        help="compile the phase NLPs of P_full to C there ('' = CasADi's VM; minutes per shape)",
    )
    parser.add_argument(
        "--full", default="{}", help="FullConfig fields as JSON, e.g. '{\"ipopt_max_time\": 1.5}'"
    )
    parser.add_argument("--nlp", default="{}", help="NlpConfig fields (P_pose, P_seq) as JSON")
    parser.add_argument("--verbose", action="store_true")
    args = parser.parse_args(argv)
    from planner.cli import blas_threads
    from planner.nlp.komo import set_blas_threads

    set_blas_threads(blas_threads())  # as montage plan does; the NLP cache is --compile-dir
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    logging.getLogger("planner.formats").setLevel(logging.WARNING)
    if args.verbose:
        logging.getLogger("planner.bounds").setLevel(logging.DEBUG)

    t_load = time.perf_counter()
    design = load_design(args.design)
    load_s = time.perf_counter() - t_load
    config = PlannerConfig(
        nlp=NlpConfig(compile_dir=args.compile_dir or None, **json.loads(args.nlp))
    )
    # The path bounds get their own compile directory (or none) for comparing compiled and
    # interpreted P_full with P_seq alike: the same configuration otherwise.
    paths_config = replace(
        config,
        nlp=replace(config.nlp, compile_dir=args.paths_compile_dir or None),
        paths=PathsConfig(full=FullConfig(**json.loads(args.full))),
    )
    order = growth_order(design)[: args.count]
    problem = make_problem(design, [order[0]], [])
    fleet = problem.fleet
    start = fleet.home()
    placed: list[str] = []
    records: list[dict[str, Any]] = []
    steps = []
    t_run = time.perf_counter()
    plan_path = args.out.with_name(args.out.stem + "-plan.json")
    for i, eid in enumerate(order):
        problem = make_problem(design, [eid], placed, workspace=problem.workspace, start=start)
        rec: dict[str, Any] = {"index": i, "element": eid}
        pose = pose_bound(problem, config, Deadline.never())
        rec["pose"] = _bound(pose)
        hint = pose_hint(problem, pose)
        seq = seq_bound(problem.with_hint(hint), config, Deadline.never())
        rec["seq"] = _bound(seq)
        if seq.feasible:
            sp = plan_paths(problem, seq, paths_config, Deadline.never())
            # As the planner does (SearchConfig.path_restarts): when the hinted P_seq
            # solution admits no path, one more from a sampled mobile base, and its paths.
            rec["path_restarts"] = 0
            if not sp.feasible:
                again = seq_bound(
                    problem.with_hint(hint), path_restart_config(config, 1), Deadline.never()
                )
                rec["path_restarts"] = 1
                rec["seq_restart"] = _bound(again)
                if again.feasible:
                    first = sp
                    sp = plan_paths(problem, again, paths_config, Deadline.never())
                    rec["paths_before_restart"] = {
                        "status": first.status.value,
                        "reason": first.reason,
                    }
                    seq = again
            by: dict[str, list[Any]] = {}
            for b in sp.records:  # P_RRT and its smoothing may run once per tree grown
                by.setdefault(b.bound, []).append(b)
            rec["paths"] = {
                "status": sp.status.value,
                "branch": sp.branch,
                "reason": sp.reason,
                "wall_s": sp.wall_time,
                "methods": [p.method for p in sp.phases],
                **{
                    name: {
                        "status": calls[-1].status.value,
                        "wall_s": sum(b.wall_time for b in calls),
                        "cpu_s": sum(b.cpu_time for b in calls),
                        "iterations": sum(b.iterations for b in calls),
                        "phases": list(calls[0].phases),
                        "reason": calls[-1].reason,
                        "calls": len(calls),
                    }
                    for name, calls in by.items()
                },
            }
            if sp.feasible:
                new = to_plan_steps(
                    sp, subgoal=i, first_order=len(steps), extra_timings=[pose, seq]
                )
                one = make_plan(design, fleet, new)
                t_v = time.perf_counter()
                rep = verify_plan(one, design, placed=placed, start=start)
                rec["verify"] = {
                    "ok": rep.ok,
                    "violations": len(rep.violations),
                    "states": rep.states,
                    "wall_s": time.perf_counter() - t_v,
                    "first": [
                        {
                            "kind": v.kind,
                            "time": v.time,
                            "bodies": list(v.bodies),
                            "depth": v.depth,
                            "detail": v.detail,
                        }
                        for v in rep.violations[:5]
                    ],
                }
                steps += new
                placed.append(eid)
                start = sp.final_configuration()
        records.append(rec)
        p = rec.get("paths", {})
        log.info(
            "%d/%d %s: seq %s %.1f s (%d restarts); paths %s via %s %s %.1f s; verify %s",
            i + 1,
            len(order),
            eid,
            seq.status.value,
            seq.wall_time,
            seq.restarts,
            p.get("status", "-"),
            p.get("branch", "-"),
            p.get("methods", ""),
            p.get("wall_s", 0.0),
            rec.get("verify", {}).get("ok", "-"),
        )
        if not rec.get("verify", {}).get("ok", True):
            log.info("   violations: %s", rec["verify"]["first"])
        _write(args, design, records, load_s, time.perf_counter() - t_run, order)
        plan = make_plan(
            design,
            fleet,
            steps,
            planning_seconds=time.perf_counter() - t_run,
            parameters={"design": str(args.design), "bench": "paths"},
        )
        plan_path.write_text(plan.to_json())
    plot(records, args.out.with_suffix(".png"))
    s = summary(records)
    log.info(
        "done: %s",
        json.dumps(
            {k: s[k] for k in ("paths_feasible", "verified_zero_violations", "rrt_percent")}
        ),
    )
    log.info("P_full wall median %s s", s["full_wall_s"]["median"])
    return 0


def plot(records: list[dict[str, Any]], out: Path) -> None:
    """Per element: the path bounds' CPU and wall time, by branch, and failures marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(11, 4))
    colours = {"full": "tab:blue", "rrt": "tab:orange"}
    for r in records:
        i = r["index"]
        p = r.get("paths")
        if not p:
            ax.axvline(i, color="0.85", lw=3, zorder=0)  # no P_seq solution: no path asked
            continue
        if p["status"] != "feasible":
            ax.plot(i, p["wall_s"], "kx")
            continue
        cpu = sum(b["cpu_s"] for k, b in p.items() if k in ("full", "rrt", "smooth"))
        ax.bar(i, p["wall_s"], color=colours[p["branch"]], alpha=0.35, width=0.8)
        ax.bar(i, cpu, color=colours[p["branch"]], width=0.5)
        if not r.get("verify", {}).get("ok", False):
            ax.plot(i, p["wall_s"] * 1.05, "rv")
    ax.set_xlabel("element (growth order)")
    ax.set_ylabel("path bounds per element [s]")
    ax.set_title(
        "P_full / P_RRT + smoothing per element: solid CPU, light wall; blue full, orange RRT; "
        "grey no P_seq; x no path; red ▼ verify violation",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _write(
    args: argparse.Namespace,
    design: Design,
    records: list[dict[str, Any]],
    load_s: float,
    run_s: float,
    order: list[str],
) -> None:
    doc = {
        "benchmark": "paths",
        "command": " ".join(["python", "bench/paths.py", *sys.argv[1:]]),
        "paths_compiled": bool(args.paths_compile_dir),
        "design": {"name": design.name, "path": str(args.design), "elements": len(design.elements)},
        "order": "grows from the support nearest the stock along the contact graph, lowest first",
        "order_ids": order,
        "skeleton": "one element per subgoal: pick, liftUp, handover, place",
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average_at_write": os.getloadavg(),
        },
        "load_s": load_s,
        "run_s": run_s,
        "summary": summary(records),
        "elements": records,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(args.out)


if __name__ == "__main__":
    raise SystemExit(main())
