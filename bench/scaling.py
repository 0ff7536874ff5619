"""Planning time against the size of the design: pavilions of 50, 100, 200, 376 and 750 segments.

    python bench/scaling.py [--sizes 50,100,200,376,750] [--no-paths]

writes ``bench/results/scaling.json`` and ``scaling.png``: total time against segment count on a
log-log plot with the fitted slope (target: under 1.2, near-linear as the receding horizon
promises; a planner that re-optimised the whole sequence would be quadratic or worse).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import RESULTS, machine, run, write

from planner import load_design
from planner.samples import generate_bundle


def main() -> int:
    """Run the sizes and write the results."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", default="50,100,200,376,750")
    ap.add_argument("--no-paths", action="store_true")
    ap.add_argument("--stability", choices=["neighbors", "statics"], default="neighbors")
    ap.add_argument(
        "--replot", action="store_true", help="recompute the slopes and the plot of the results"
    )
    ap.add_argument(
        "--append",
        action="store_true",
        help="keep the rows of the other sizes in the results file (a size run apart, e.g. "
        "750 on a second core while the smaller ones run)",
    )
    args = ap.parse_args()
    name = "scaling" + ("-no-paths" if args.no_paths else "")
    if args.replot:
        doc = json.loads((RESULTS / f"{name}.json").read_text())
        doc["slope"] = _slope(doc["runs"], "wall_seconds")
        doc["cpu_slope"] = _slope(doc["runs"], "cpu_seconds")
        write(name, doc)
        _plot(doc["runs"], RESULTS / f"{name}.png")
        return 0
    sizes = [int(s) for s in args.sizes.split(",")]
    rows: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            path = Path(tmp) / f"pavilion-{n}.zip"
            generate_bundle("pavilion", path, segments=n)
            design = load_design(path)
            _plan, figures = run(design, {"stability": args.stability, "paths": not args.no_paths})
            rows.append(figures)
            # Read the file again at each write: another process may have added its size.
            kept = _other_sizes(name, sizes) if args.append else []
            table = sorted([*kept, *rows], key=lambda r: r["elements"])
            slope, cpu_slope = _slope(table, "wall_seconds"), _slope(table, "cpu_seconds")
            write(
                name,
                {
                    "benchmark": "planning time against design size (pavilions)",
                    "command": "python bench/scaling.py " + " ".join(sys.argv[1:]),
                    "machine": machine(),
                    "target_slope": 1.2,
                    "slope": slope,
                    "cpu_slope": cpu_slope,
                    "runs": table,
                },
            )
            print(
                f"{n}: {figures['placed']}/{figures['elements']} in "
                f"{figures['wall_seconds']:.1f} s; slope so far {slope}",
                flush=True,
            )
    _plot(table, RESULTS / f"{name}.png")
    return 0


def _other_sizes(name: str, sizes: list[int]) -> list[dict]:
    """The rows of the results file for sizes other than these."""
    path = RESULTS / f"{name}.json"
    if not path.exists():
        return []
    return [r for r in json.loads(path.read_text())["runs"] if r["elements"] not in sizes]


def _slope(rows: list[dict], key: str) -> float | None:
    """The log-log slope of ``key`` against the element count (runs that placed parts)."""
    ok = [r for r in rows if r["placed"]]
    if len(ok) < 2:
        return None
    x = np.log([r["elements"] for r in ok])
    y = np.log([r[key] for r in ok])
    return float(np.polyfit(x, y, 1)[0])


def _plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    n = [r["elements"] for r in rows]
    t = [r["wall_seconds"] for r in rows]
    c = [r["cpu_seconds"] for r in rows]
    ax.loglog(n, t, "o-", label=f"wall (slope {_slope(rows, 'wall_seconds') or 0:.2f})")
    ax.loglog(n, c, "s-", label=f"CPU (slope {_slope(rows, 'cpu_seconds') or 0:.2f})")
    ax.loglog(n, [t[0] * x / n[0] for x in n], "--", color="grey", label="linear")
    ax.set_xlabel("segments")
    ax.set_ylabel("planning time (s)")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    sys.exit(main())
