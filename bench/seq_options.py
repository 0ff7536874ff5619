"""P_seq (or P_pose) under IPOPT option variants, side by side on the same elements (issue #3's
50 ms).

The variants are IPOPT options, the threads of the BLAS under MUMPS, and fields of the NLPs'
configuration (``NLP``: e.g. the Hessian without the clearance rows' curvature).

    python bench/seq_options.py [--design samples/pavilion-376.zip] [--limit 40]

The elements are taken in build order (as ``bench/bounds.py``); for each, P_pose runs once with
the default options and every variant solves P_seq from the same start and hint, in an order
that rotates from element to element so that no variant always runs first on a noisy machine.
The next element starts where the default variant's solution ended. A solution counts only
when the independent replay (coal, at every switch) accepts it. With ``--bound pose`` the
variants solve P_pose instead (each element's P_seq then solved once, with the first variant,
for the next start).

writes ``bench/results/seq_options.json``: per variant the median and p95 of wall and CPU time,
IPOPT iterations, the success rate, and the ratio of each median to the default's.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bounds import PAVILION, build_order, element_problem, pose_hint, replay, stats

from planner import load_design
from planner.bounds import pose_bound, seq_bound
from planner.config import NlpConfig, PlannerConfig
from planner.deadline import Deadline
from planner.nlp.komo import BLAS_THREADS, set_blas_threads
from planner.problem import make_problem

#: name → IPOPT options added to the defaults.
VARIANTS: dict[str, tuple[tuple[str, Any], ...]] = {
    "default": (),
    "limited-memory Hessian": (("hessian_approximation", "limited-memory"),),
    "adaptive barrier": (("mu_strategy", "adaptive"),),
    "no NLP scaling": (("nlp_scaling_method", "none"),),
    "MUMPS without scaling": (("mumps_permuting_scaling", 0), ("mumps_scaling", 0)),
    "tol 1e-2": (("tol", 1e-2), ("acceptable_tol", 1e-2)),
    "SPRAL": (("linear_solver", "spral"),),
    "mu_init 1e-3": (("mu_init", 1e-3),),
    "bound push 1e-4": (("bound_push", 1e-4), ("bound_frac", 1e-4)),
    "mu_init 1e-3 + bound push 1e-4": (
        ("mu_init", 1e-3),
        ("bound_push", 1e-4),
        ("bound_frac", 1e-4),
    ),
    "stop when feasible": (
        ("acceptable_iter", 1),
        ("acceptable_tol", 1e10),
        ("acceptable_dual_inf_tol", 1e10),
        ("acceptable_constr_viol_tol", 1e-6),
        ("acceptable_compl_inf_tol", 1e-2),
    ),
    "theta_max_fact 10": (("theta_max_fact", 10.0),),
    "obj scaling 0.1": (("obj_scaling_factor", 0.1),),
    "least-squares multipliers at start": (("constr_mult_init_max", 1000.0),),
    "zero multipliers at start": (("constr_mult_init_max", 0.0),),
    "MUMPS AMD ordering": (("mumps_pivot_order", 0),),
    "no plane pull": (),
    "plane pull 1": (),
    "2 BLAS threads": (),
    "clearance curvature": (),
    "no lam_p": (),
    "no lam_p + callback 1000": (),
    "8 faces per slot": (),
    "6 faces per slot": (),
    "2 element slots": (),
    "6 obstacle slots": (),
    "no separation curvature": (),
    "fewest slots": (),
    "full slots only": (),
    "lean element capsules 2": (),
    "lean obstacle slots 2": (),
    "lean with self rows": (),
}

#: name → NlpConfig fields of a variant (the others keep the defaults).
NLP: dict[str, dict[str, Any]] = {
    "clearance curvature": {"collision_curvature": True},
    "8 faces per slot": {"slot_faces": 8},
    "6 faces per slot": {"slot_faces": 6},
    "2 element slots": {"element_slots": 2},
    "6 obstacle slots": {"obstacle_slots": 6},
    "no separation curvature": {"separation_curvature": False},
    "fewest slots": {"element_slots": 1, "obstacle_slots": 3},
    "full slots only": {"lean_obstacle_slots": 0},
    "lean element capsules 2": {"lean_element_capsules": 2},
    "lean obstacle slots 2": {"lean_obstacle_slots": 2},
    "lean with self rows": {"lean_self_rows": True},
    "no plane pull": {"separation_weight": 0.0},
    "plane pull 1": {"separation_weight": 1.0},
    "no lam_p": {"solver_options": (("calc_lam_p", False),)},
    "no lam_p + callback 1000": {
        "solver_options": (("calc_lam_p", False), ("iteration_callback_step", 1000)),
    },
}

#: name → threads of CasADi's OpenBLAS under MUMPS (planner.nlp.komo.set_blas_threads); the
#: others run with the planner's default, BLAS_THREADS. Two is CasADi's own default here.
THREADS: dict[str, int] = {"2 BLAS threads": 2}


def main() -> int:
    """Run the variants and write the results."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--design", type=Path, default=PAVILION)
    ap.add_argument("--limit", type=int, default=40)
    ap.add_argument("--compile-dir", default=str(Path.home() / ".cache" / "montage" / "nlp"))
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument(
        "--bound",
        choices=("seq", "pose"),
        default="seq",
        help="the bound the variants solve (pose: P_pose, each element's P_seq then solved "
        "once with the first variant, for the next start)",
    )
    ap.add_argument(
        "--out", type=Path, default=Path(__file__).resolve().parent / "results" / "seq_options.json"
    )
    args = ap.parse_args()
    names = [v for v in args.variants.split(",") if v]
    configs = {
        v: PlannerConfig(
            nlp=NlpConfig(
                compile_dir=args.compile_dir or None, ipopt_options=VARIANTS[v], **NLP.get(v, {})
            )
        )
        for v in names
    }
    base = configs[names[0]]
    design = load_design(args.design)
    order = build_order(design)[: args.limit]
    problem = make_problem(design, [order[0]], [])
    start = problem.fleet.home()
    rows: dict[str, list[dict[str, Any]]] = {v: [] for v in names}
    t_run = time.perf_counter()
    for i, eid in enumerate(order):
        problem, _reset = element_problem(design, order, i, problem.workspace, start)
        start = dict(problem.start)
        pose = pose_bound(problem, base, Deadline.never())
        hint = pose_hint(problem, pose)
        rotated = names[i % len(names) :] + names[: i % len(names)]
        ends: dict[str, Any] = {}
        for v in rotated:
            set_blas_threads(THREADS.get(v, BLAS_THREADS))
            if args.bound == "pose":
                r = pose_bound(problem, configs[v], Deadline.never())
                ok = r.feasible
            else:
                r = seq_bound(problem.with_hint(hint), configs[v], Deadline.never())
                ok = r.feasible and replay(problem, r) == ""
            rows[v].append(
                {
                    "element": eid,
                    "ok": ok,
                    "wall_s": r.wall_time,
                    "cpu_s": r.cpu_time,
                    "iterations": r.iterations,
                    "restarts": r.restarts,
                    "first": i == 0,
                }
            )
            if ok and args.bound == "seq":
                ends[v] = r.final_configuration()
        if args.bound == "pose":
            set_blas_threads(BLAS_THREADS)
            r = seq_bound(problem.with_hint(hint), base, Deadline.never())
            if r.feasible:
                ends[names[0]] = r.final_configuration()
        if ends.get(names[0]) is not None:
            start = ends[names[0]]
        print(
            f"{i + 1}/{len(order)} {eid}: "
            + ", ".join(f"{v} {rows[v][-1]['wall_s'] * 1e3:.0f} ms" for v in names),
            flush=True,
        )
    summary: dict[str, Any] = {}
    for v in names:
        warm = [r for r in rows[v] if not r["first"]]
        summary[v] = {
            "ipopt_options": dict(VARIANTS[v]),
            "nlp": NLP.get(v, {}),
            "blas_threads": THREADS.get(v, BLAS_THREADS),
            "success_rate": sum(r["ok"] for r in rows[v]) / len(rows[v]),
            "wall_s": stats([r["wall_s"] for r in warm]),
            "cpu_s": stats([r["cpu_s"] for r in warm]),
            "iterations": stats([float(r["iterations"]) for r in warm]),
        }
    ref = summary[names[0]]
    for v in names:
        for key in ("wall_s", "cpu_s"):
            m, m0 = summary[v][key]["median"], ref[key]["median"]
            summary[v][f"{key}_median_ratio_to_default"] = m / m0 if m and m0 else None
    doc = {
        "benchmark": f"P_{args.bound} under IPOPT option variants, side by side",
        "command": "python bench/seq_options.py " + " ".join(sys.argv[1:]),
        "compiled": bool(args.compile_dir),
        "design": str(args.design),
        "elements": len(order),
        "machine": {"cpus": os.cpu_count(), "load_average_at_end": os.getloadavg()},
        "run_s": time.perf_counter() - t_run,
        "summary": summary,
        "per_element": rows,
    }
    out: Path = args.out
    out.write_text(json.dumps(doc, indent=1, default=float) + "\n")
    for v in names:
        s = summary[v]
        print(
            f"{v}: median {s['wall_s']['median'] * 1e3:.0f} ms wall, "
            f"{s['cpu_s']['median'] * 1e3:.0f} ms CPU, "
            f"{s['iterations']['median']:.0f} it, success {s['success_rate']:.2f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
