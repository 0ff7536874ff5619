"""Planning time against the size of the design: pavilions of 50, 100, 200, 376 and 750 segments.

    python bench/scaling.py [--sizes 50,100,200,376,750] [--no-paths]

writes ``bench/results/scaling.json`` and ``scaling.png``: total time against segment count on a
log-log plot with the fitted slope (target: under 1.2, near-linear as the receding horizon
promises; a planner that re-optimised the whole sequence would be quadratic or worse).
"""

from __future__ import annotations

import argparse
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
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            path = Path(tmp) / f"pavilion-{n}.zip"
            generate_bundle("pavilion", path, segments=n)
            design = load_design(path)
            _plan, figures = run(design, {"stability": args.stability, "paths": not args.no_paths})
            rows.append(figures)
            ok = [r for r in rows if r["placed"]]
            slope = None
            if len(ok) >= 2:
                x = np.log([r["elements"] for r in ok])
                y = np.log([r["wall_seconds"] for r in ok])
                slope = float(np.polyfit(x, y, 1)[0])
            write(
                "scaling" + ("-no-paths" if args.no_paths else ""),
                {
                    "benchmark": "planning time against design size (pavilions)",
                    "command": "python bench/scaling.py " + " ".join(sys.argv[1:]),
                    "machine": machine(),
                    "target_slope": 1.2,
                    "slope": slope,
                    "runs": rows,
                },
            )
            print(
                f"{n}: {figures['placed']}/{figures['elements']} in "
                f"{figures['wall_seconds']:.1f} s; slope so far {slope}",
                flush=True,
            )
    _plot(rows, RESULTS / ("scaling" + ("-no-paths" if args.no_paths else "") + ".png"))
    return 0


def _plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    n = [r["elements"] for r in rows]
    t = [r["wall_seconds"] for r in rows]
    ax.loglog(n, t, "o-", label="Montage")
    ax.loglog(n, [t[0] * x / n[0] for x in n], "--", color="grey", label="linear")
    ax.set_xlabel("segments")
    ax.set_ylabel("planning time (s)")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    sys.exit(main())
