"""Regenerate the committed sample bundles and previews: ``python -m planner.samples``.

Writes ``samples/<name>.zip`` and ``samples/<name>.png`` for each default sample (or the
ones named on the command line) and logs each one's figures and generation time.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

from planner.samples._bundle import write_bundle
from planner.samples._registry import SAMPLES

log = logging.getLogger("planner.samples")

#: Camera (elevation, azimuth in degrees) per sample: the pavilion seen over a foot, with
#: two openings in view.
VIEWS = {"pavilion": (22.0, 130.0)}


def main(argv: list[str] | None = None) -> int:
    """Write the bundles (and previews unless ``--no-png``) into ``--out``."""
    parser = argparse.ArgumentParser(prog="python -m planner.samples", description=__doc__)
    parser.add_argument("names", nargs="*", default=list(SAMPLES), help="samples to build")
    parser.add_argument("--out", default="samples", help="folder to write into")
    parser.add_argument("--no-png", action="store_true", help="skip the preview pictures")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in args.names:
        start = time.perf_counter()
        design = SAMPLES[name]()
        elapsed = time.perf_counter() - start
        zip_path = out / f"{design.name}.zip"
        write_bundle(zip_path, design.spec, design.meshes)
        log.info(
            "%s: %.2f s, %s", zip_path, elapsed, json.dumps(design.spec["metadata"]["figures"])
        )
        if not args.no_png:
            from planner.samples.render import render_preview

            elev, azim = VIEWS.get(name, (28.0, -60.0))
            render_preview(design, out / f"{design.name}.png", elev=elev, azim=azim)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
