"""The paper's Table III on the pavilion: ψ ∈ {neighbors, statics} × n_max ∈ {1, 2, 3}.

    python bench/table3.py [--design samples/pavilion-376.zip] [--runs neighbors:1,statics:1]
                           [--no-paths] [--time-limit SECONDS] [--from-plans PLAN.json …]

writes ``bench/results/table3.json`` and ``bench/results/table3.md``: restarts %, RRT %, time per
bound (logic & P_stab, P_pose, P_seq, P_RRT & P_full) and total, beside the paper's figures
(hours on one Xeon core; ours on this machine). Each finished run is written at once, so a
grid stopped halfway keeps what it measured. ``--from-plans`` adds rows for plans that
``montage plan`` made (the same engine entry, ``planner.run.plan_design``), read from their
summaries, so that a long run with paths made in the background enters the table beside the
grid; those rows are marked ``"source": "plan"``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import RESULTS, machine, plan_figures, run, write

from planner import load_design
from planner.plan import Plan

#: Table III of the paper: (ψ, n_max) → restarts %, RRT %, hours per bound, total hours.
PAPER = {
    ("statics", 1): (10.0, 33.4, 3.81, 0.09, 0.79, 0.83, 5.5),
    ("statics", 2): (22.3, 64.3, 2.87, 0.07, 2.54, 1.40, 6.9),
    ("statics", 3): (25.9, 77.4, 2.70, 0.07, 3.88, 1.53, 8.2),
    ("neighbors", 1): (17.9, 42.3, 0.02, 0.12, 1.03, 1.21, 2.4),
    ("neighbors", 2): (28.7, 65.1, 0.01, 0.09, 3.42, 1.71, 5.2),
    ("neighbors", 3): (29.2, 75.1, 0.01, 0.07, 3.95, 1.70, 5.7),
}
GRID = [(psi, n) for psi in ("neighbors", "statics") for n in (1, 2, 3)]
#: The bounds the columns of the table count (of the kept steps).
_COUNTED = ("stab", "pose", "seq", "full", "rrt")


def _markdown(rows: list[dict]) -> str:
    head = (
        "| ψ | n_max | paths | placed | restarts % | RRT % | logic & P_stab | P_pose | P_seq | "
        "P_RRT & P_full | rest | total | paper total | code |\n" + "|---" * 14 + "|\n"
    )
    lines = []
    for r in rows:
        b = {k: v / 60 for k, v in r["bound_seconds"].items()}
        psi, n_max = r["params"]["stability"], r["params"]["n_max"]
        cells = [
            psi,
            str(n_max),
            "yes" if r["params"].get("paths", True) else "no",
            f"{r['placed']}/{r['elements']}",
            f"{r['restarts_percent']:.1f}",
            f"{r['rrt_percent']:.1f}",
            f"{b.get('stab', 0):.1f} min",
            f"{b.get('pose', 0):.1f} min",
            f"{b.get('seq', 0):.1f} min",
            f"{b.get('full', 0) + b.get('rrt', 0):.1f} min",
            # The columns before count the bounds of the steps the plan kept; the rest is
            # the way-in look-ahead, failed subgoals and steps undone, and the search's own work.
            f"{r['wall_seconds'] / 60 - sum(b.get(k, 0) for k in _COUNTED):.1f} min",
            f"{r['wall_seconds'] / 60:.1f} min",
            f"{PAPER[(psi, n_max)][-1]} h",
            r.get("code") or "—",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return head + "\n".join(lines) + "\n"


def _row_from_plan(path: Path) -> dict:
    """A Table III row from a finished plan's summary."""
    return {"source": "plan", "plan": str(path), **plan_figures(Plan.from_json(path.read_bytes()))}


def main() -> int:
    """Run the grid (or a part of it) and write the results."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--design", default="samples/pavilion-376.zip")
    ap.add_argument("--runs", help="e.g. neighbors:1,statics:1 (default: the whole grid)")
    ap.add_argument("--no-paths", action="store_true")
    ap.add_argument("--time-limit", type=float, default=None)
    ap.add_argument("--from-plans", nargs="*", type=Path, default=[])
    ap.add_argument("--save-plans", type=Path, help="write each run's plan into this folder")
    ap.add_argument(
        "--append", action="store_true", help="keep the rows of bench/results/table3.json"
    )
    ap.add_argument(
        "--drop-plan-rows",
        action="store_true",
        help="with --append: leave out the kept rows that came from plans (--from-plans)",
    )
    args = ap.parse_args()
    grid = GRID
    if args.runs:
        grid = [(p, int(n)) for p, n in (item.split(":") for item in args.runs.split(","))]
    if args.runs == "":
        grid = []
    design = load_design(args.design)
    rows: list[dict] = []
    if args.append and (RESULTS / "table3.json").exists():
        rows = json.loads((RESULTS / "table3.json").read_text())["runs"]
        if args.drop_plan_rows:
            rows = [r for r in rows if r.get("source") != "plan"]
    rows += [_row_from_plan(p) for p in args.from_plans]
    if not grid:
        _write(args, rows)
    for psi, n_max in grid:
        params = {"stability": psi, "n_max": n_max, "paths": not args.no_paths}
        if args.time_limit:
            params["time_limit_s"] = args.time_limit
        plan, figures = run(design, params)
        if args.save_plans:
            args.save_plans.mkdir(parents=True, exist_ok=True)
            name = f"{psi}-{n_max}{'' if params['paths'] else '-no-paths'}.json"
            (args.save_plans / name).write_text(plan.to_json())
        figures["source"] = "table3"
        rows.append(figures)
        _write(args, rows)
        print(
            f"{psi} n_max={n_max}: {figures['placed']}/{figures['elements']} in "
            f"{figures['wall_seconds'] / 60:.1f} min",
            flush=True,
        )
    return 0


def _write(args: argparse.Namespace, rows: list[dict]) -> None:
    doc = {
        "benchmark": "Table III on the pavilion",
        "command": "python bench/table3.py " + " ".join(sys.argv[1:]),
        "design": args.design,
        "machine": machine(),
        "paper": {f"{k[0]}:{k[1]}": v for k, v in PAPER.items()},
        "runs": rows,
    }
    write("table3", doc)
    (RESULTS / "table3.md").write_text(_markdown(rows))


if __name__ == "__main__":
    sys.exit(main())
