"""P_full's phase NLPs under IPOPT option variants, side by side on the same NLPs (issue #4).

    python bench/full_options.py [--count 14] [--compile-dir DIR]

The pavilion's first ``--count`` parts are planned as in ``bench/paths.py`` (growth order, one
part per subgoal, P_pose → P_seq → paths), and every solve of a compiled P_full phase NLP on the
way is recorded: its start, parameters, bounds and fixed variables. Then each recorded NLP is
solved again under every variant, the variants in an order that rotates from NLP to NLP so that
none always runs first on a noisy machine. A solve counts as feasible when its largest bound
or row violation is at most 1e-5 (the exact path check is not re-run: the variants are compared
on the same NLP, not on what the planner would do next).

writes ``bench/results/full_options.json``: per variant the median, p95 and sum of CPU time
per solve, IPOPT iterations, feasible solves, and the ratios of the median and the sum to the
first variant's (the planner's options of the time).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from paths import growth_order, stats

import planner.nlp.komo as komo
from planner import load_design
from planner.bounds import pose_bound, seq_bound
from planner.config import NlpConfig, PlannerConfig
from planner.deadline import Deadline
from planner.paths import plan_paths
from planner.problem import make_problem

PAVILION = Path(__file__).resolve().parents[1] / "samples" / "pavilion-376.zip"

_WARM = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-6,
    "warm_start_mult_bound_push": 1e-6,
}

#: name → IPOPT options over the compiled NLP's own. The first is the reference.
VARIANTS: dict[str, dict[str, Any]] = {
    "as planned": {},
    "cold start, adaptive barrier": {
        "warm_start_init_point": "no",
        "mu_strategy": "adaptive",
        "mu_init": 0.1,
    },
    "cold start, monotone barrier": {
        "warm_start_init_point": "no",
        "mu_strategy": "monotone",
        "mu_init": 0.1,
    },
    "warm start, adaptive barrier": {**_WARM, "mu_strategy": "adaptive", "mu_init": 1e-4},
    "warm start, monotone barrier from 1e-3": {**_WARM, "mu_strategy": "monotone", "mu_init": 1e-3},
}


def record(design_path: Path, count: int, compile_dir: str) -> list[tuple[Any, ...]]:
    """Plan the first parts with paths; every compiled P_full phase NLP solve on the way."""
    solves: list[tuple[Any, ...]] = []
    original = komo.KomoNlp.solve

    def recording(self: komo.KomoNlp, x0: Any, p: Any, should_stop: Any = None, fixed: Any = None):
        out = original(self, x0, p, should_stop, fixed)
        if self.name.startswith("full_") and self.library is not None:
            f = None if fixed is None else np.array(fixed)
            solves.append((self, np.array(x0), np.array(p), f))
        return out

    komo.KomoNlp.solve = recording  # type: ignore[method-assign]
    try:
        design = load_design(design_path)
        config = replace(PlannerConfig(), nlp=replace(NlpConfig(), compile_dir=compile_dir))
        order = growth_order(design)[:count]
        problem = make_problem(design, [order[0]], [])
        start = problem.fleet.home()
        placed: list[str] = []
        for eid in order:
            problem = make_problem(design, [eid], placed, workspace=problem.workspace, start=start)
            pose = pose_bound(problem, config, Deadline.never())
            hint = None
            if pose.feasible and pose.configurations is not None:
                hint = {
                    problem.fleet.mobile.name: pose.configurations[problem.fleet.mobile.name][-1]
                }
            seq = seq_bound(problem.with_hint(hint), config, Deadline.never())
            if not seq.feasible:
                break
            sp = plan_paths(problem, seq, config, Deadline.never())
            print(f"{eid}: {sp.status.value} via {sp.branch}; {len(solves)} solves", flush=True)
            if not sp.feasible:
                break
            placed.append(eid)
            start = sp.final_configuration()
    finally:
        komo.KomoNlp.solve = original  # type: ignore[method-assign]
    return solves


def main(argv: list[str] | None = None) -> int:
    """Record, re-solve under every variant, write the results."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--design", type=Path, default=PAVILION)
    ap.add_argument("--count", type=int, default=14)
    ap.add_argument("--compile-dir", default=str(Path.home() / ".cache" / "montage" / "nlp"))
    ap.add_argument(
        "--out",
        type=Path,
        default=Path(__file__).resolve().parent / "results" / "full_options.json",
    )
    args = ap.parse_args(argv)
    from planner.cli import blas_threads
    from planner.nlp.komo import set_blas_threads

    set_blas_threads(blas_threads())  # as montage plan does; the NLP cache is --compile-dir
    if not args.compile_dir:
        ap.error("the variants re-use the compiled NLPs: give --compile-dir")
    t_run = time.perf_counter()
    solves = record(args.design, args.count, args.compile_dir)
    names = list(VARIANTS)
    nlps: dict[tuple[str, str], komo.KomoNlp] = {}
    rows: dict[str, list[dict[str, float]]] = {v: [] for v in names}
    for i, (nlp, x0, p, fixed) in enumerate(solves):
        lbx, ubx = nlp.lbx.copy(), nlp.ubx.copy()
        if fixed is not None and fixed.any():
            lbx[fixed] = ubx[fixed] = x0[fixed]
        for v in names[i % len(names) :] + names[: i % len(names)]:
            key = (v, nlp.name)
            if key not in nlps:
                nlps[key] = nlp.with_options(VARIANTS[v])
            solver = nlps[key].solver
            t0 = time.process_time()
            out = solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=nlp.lbg, ubg=nlp.ubg)
            cpu = time.process_time() - t0
            g, x = np.asarray(out["g"]).ravel(), np.asarray(out["x"]).ravel()
            violation = float(max(0.0, np.max(np.r_[nlp.lbg - g, g - nlp.ubg, lbx - x, x - ubx])))
            its = float(solver.stats()["iter_count"])
            rows[v].append({"cpu_s": cpu, "iterations": its, "feasible": float(violation <= 1e-5)})
    ref = rows[names[0]]
    summary: dict[str, Any] = {}
    for v in names:
        times = [r["cpu_s"] for r in rows[v]]
        summary[v] = {
            "ipopt_options": VARIANTS[v],
            "cpu_s": stats(times),
            "cpu_s_sum": float(np.sum(times)),
            "iterations": stats([r["iterations"] for r in rows[v]]),
            "feasible": int(sum(r["feasible"] for r in rows[v])),
            "cpu_median_ratio": float(np.median(times) / np.median([r["cpu_s"] for r in ref])),
            "cpu_sum_ratio": float(np.sum(times) / np.sum([r["cpu_s"] for r in ref])),
        }
        print(v, json.dumps(summary[v]), flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    doc = {
        "benchmark": "P_full phase NLPs under IPOPT option variants, side by side",
        "command": "python bench/full_options.py " + " ".join(argv or sys.argv[1:]),
        "design": str(args.design),
        "parts": args.count,
        "solves": len(solves),
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "load_average_at_end": list(os.getloadavg()),
        },
        "run_s": time.perf_counter() - t_run,
        "summary": summary,
    }
    args.out.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
