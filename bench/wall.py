"""wall_52 end to end against the reference: a KOMO planner (the `robotic` package, C++), horizon 1,
fixed order, placed 50 of the 52 blocks at 1.7 s CPU per block (median) on this machine.

Ours plans the order by stability and places every block:

    python bench/wall.py [--no-paths] [--stability neighbors|statics]

writes ``bench/results/wall.json``: blocks placed, CPU per block (median, p95), time per bound,
whether every partial structure stands by ψ_statics, and the replay's violations.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import machine, run, write

from planner import load_design
from planner.stability import StaticsModel

REFERENCE = {"placed": 50, "of": 52, "cpu_per_block_median_s": 1.7, "order": "fixed"}


def main() -> int:
    """Run the benchmark and write its results."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument(
        "--design", default=str(Path(__file__).resolve().parents[2] / "shared/designs/wall_52")
    )
    ap.add_argument("--stability", choices=["neighbors", "statics"], default="neighbors")
    ap.add_argument("--no-paths", action="store_true")
    ap.add_argument("--save-plan", type=Path, help="also write the plan there")
    args = ap.parse_args()
    design = load_design(args.design)
    params = {"stability": args.stability, "paths": not args.no_paths, "t_subgoal": 60}
    plan, figures = run(design, params, verify=not args.no_paths)
    if args.save_plan:
        args.save_plan.write_text(plan.to_json())
    model = StaticsModel.build(design)
    order = [s.element for s in plan.steps]
    unstable = [
        order[k - 1] for k in range(1, len(order) + 1) if not model.evaluate(order[:k]).stable
    ]
    figures["unstable_partial_states"] = unstable
    figures["order"] = order
    doc = {
        "benchmark": "wall_52 end to end",
        "command": "python bench/wall.py " + " ".join(sys.argv[1:]),
        "machine": machine(),
        "reference": REFERENCE,
        "result": figures,
        "ratio_cpu_per_block": (
            figures["cpu_per_element_median"] / REFERENCE["cpu_per_block_median_s"]
            if figures["cpu_per_element_median"]
            else None
        ),
    }
    path = write("wall" + ("-no-paths" if args.no_paths else ""), doc)
    print(
        f"{figures['placed']}/{figures['elements']} placed, CPU/block median "
        f"{figures['cpu_per_element_median']:.3f} s (reference 1.7 s), unstable states "
        f"{len(unstable)}; wrote {path}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
