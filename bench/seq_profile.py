"""Where P_seq's time goes: IPOPT's calls into the compiled NLP against its own work (issue #3).

Run from the repository root::

    python bench/seq_profile.py [--limit 40]

The elements are taken in build order (as ``bench/bounds.py``: P_pose, then P_seq from its
final configuration, each element starting where the last one ended). For every IPOPT solve of
P_seq, CasADi's solver statistics give the process time spent in each of the NLP's compiled
functions (objective, its gradient, the constraint rows, their Jacobian, the Hessian of the
Lagrangian), and the process time of the whole call is measured around it; the rest is IPOPT's
own work (the KKT factorisation by
MUMPS, the line search). The statistics are read by wrapping ``KomoNlp.solve`` in this process
(instrumentation only: the solve itself is the planner's).

Writes ``bench/results/seq_profile.json``: per element the solve's process time and iterations
and the share of each function; summary: medians of each per-solve time, per-call times, and the
shares of the total.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _common import machine, write
from bounds import PAVILION, build_order, element_problem, pose_hint

import planner.nlp.komo as komo
from planner import load_design
from planner.bounds import pose_bound, seq_bound
from planner.config import NlpConfig, PlannerConfig
from planner.deadline import Deadline
from planner.problem import make_problem

#: CasADi's statistic → what it times.
PARTS = {
    "nlp_hess_l": "Hessian of the Lagrangian",
    "nlp_jac_g": "Jacobian of the rows",
    "nlp_g": "rows",
    "nlp_grad_f": "gradient of the objective",
    "nlp_f": "objective",
}


def main() -> int:
    """Profile P_seq over the first ``--limit`` elements and write the results."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--design", type=Path, default=PAVILION)
    ap.add_argument("--limit", type=int, default=40)
    ap.add_argument("--compile-dir", default=str(Path.home() / ".cache" / "montage" / "nlp"))
    args = ap.parse_args()
    from planner.cli import blas_threads
    from planner.nlp.komo import set_blas_threads

    set_blas_threads(blas_threads())  # as montage plan does; the NLP cache is --compile-dir
    solves: list[dict[str, Any]] = []
    original = komo.KomoNlp.solve

    def solve(self: komo.KomoNlp, *a: Any, **k: Any) -> komo.KomoSolution:
        t0 = time.process_time()
        out = original(self, *a, **k)
        cpu = time.process_time() - t0
        stats = self.solver.stats()
        solves.append(
            {
                "nlp": self.name,
                "iterations": out.iterations,
                "total_s": cpu,
                **{p: float(stats.get(f"t_proc_{p}", 0.0)) for p in PARTS},
                **{f"calls_{p}": int(stats.get(f"n_call_{p}", 0)) for p in PARTS},
            }
        )
        return out

    komo.KomoNlp.solve = solve  # type: ignore[method-assign]
    config = PlannerConfig(nlp=NlpConfig(compile_dir=args.compile_dir or None))
    design = load_design(args.design)
    order = build_order(design)[: args.limit]
    problem = make_problem(design, [order[0]], [])
    start: Any = problem.fleet.home()
    rows: list[dict[str, Any]] = []
    t_run = time.perf_counter()
    for i, eid in enumerate(order):
        problem, _reset = element_problem(design, order, i, problem.workspace, start)
        start = dict(problem.start)
        pose = pose_bound(problem, config, Deadline.never())
        hint = pose_hint(problem, pose)
        first = len(solves)
        r = seq_bound(problem.with_hint(hint), config, Deadline.never())
        if r.feasible:
            start = r.final_configuration()
        mine = [s for s in solves[first:] if s["nlp"].startswith("seq")]
        rows.append({"element": eid, "status": r.status.value, "first": i == 0, "solves": mine})
        print(f"{i + 1}/{len(order)} {eid}: {r.status.value} {r.cpu_time * 1e3:.0f} ms", flush=True)
    warm = [s for row in rows if not row["first"] for s in row["solves"]]
    total = sum(s["total_s"] for s in warm)
    summary: dict[str, Any] = {
        "solves": len(warm),
        "median_solve_s": float(np.median([s["total_s"] for s in warm])),
        "median_iterations": float(np.median([s["iterations"] for s in warm])),
        "share_of_total": {},
        "median_per_call_ms": {},
    }
    for p, words in PARTS.items():
        summary["share_of_total"][words] = sum(s[p] for s in warm) / total
        calls = [s[p] / s[f"calls_{p}"] * 1e3 for s in warm if s[f"calls_{p}"]]
        summary["median_per_call_ms"][words] = float(np.median(calls)) if calls else None
    summary["share_of_total"]["IPOPT's own work (MUMPS, line search)"] = 1.0 - sum(
        summary["share_of_total"].values()
    )
    doc = {
        "benchmark": "seq_profile",
        "command": "python bench/seq_profile.py " + " ".join(sys.argv[1:]),
        "design": str(args.design),
        "machine": machine(),
        "run_s": time.perf_counter() - t_run,
        "summary": summary,
        "elements": rows,
    }
    print(write("seq_profile", doc))
    for words, share in summary["share_of_total"].items():
        print(f"{100 * share:5.1f} %  {words}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
