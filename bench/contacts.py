"""Contact detection over the samples and the real designs: time and graph, for two versions.

Run from the repository root: ``python bench/contacts.py --dump OUT.json`` writes, for each
design, the time :func:`planner.contacts.detect_contacts` took (best of ``--repeat`` loads)
and its contact graph (pairs, kinds, areas, depths). ``--compare BEFORE.json AFTER.json``
prints what changed between two dumps: run the first with ``PYTHONPATH`` on an older
checkout of ``planner/`` (``git archive main planner | tar -x -C /tmp/old``), the second on
this one. The timber frame is loaded with its two supports marked and overlaps as joints.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ["wall-40", "arch-15", "vault-49", "dome-120", "pavilion-376"]
REAL = ["wall_52", "crossvault_184", "timber_reciprocal_144"]


def _shared() -> Path:
    env = os.environ.get("MONTAGE_SHARED_DESIGNS")
    if env:
        return Path(env)
    for p in ROOT.parents:
        if (p / "shared" / "designs").is_dir():
            return p / "shared" / "designs"
    return ROOT.parent / "shared" / "designs"


def _measure(src: Path, options: dict[str, Any], repeat: int) -> dict[str, Any]:
    import planner.formats.build as build
    from planner import load_design

    inner = build.detect_contacts
    times: list[float] = []

    def timed(*args: Any, **kwargs: Any) -> Any:
        t0 = time.process_time()
        out = inner(*args, **kwargs)
        times.append(time.process_time() - t0)
        return out

    build.detect_contacts = timed  # type: ignore[assignment]
    try:
        for _ in range(repeat):
            design = load_design(src, **options)
    finally:
        build.detect_contacts = inner  # type: ignore[assignment]
    return {
        "contacts_cpu_s": min(times),
        "pairs": {
            f"{c.a}|{c.b}": {
                "kind": c.kind,
                "area": round(c.area, 6),
                "depth": round(c.depth, 6),
                "interfaces": len(c.interfaces),
            }
            for c in design.contacts
        },
        "ground": sorted(c.a for c in design.ground_contacts),
    }


def dump(out: Path, repeat: int, only: list[str] | None) -> None:
    """Measure every design (or those in ``only``) and write the results to ``out``."""
    shared = _shared()
    sources: dict[str, tuple[Path, dict[str, Any]]] = {
        s: (ROOT / "samples" / f"{s}.zip", {}) for s in SAMPLES
    }
    sources |= {r: (shared / r, {}) for r in REAL}
    sources["timber_reciprocal_144"] = (
        shared / "timber_reciprocal_144",
        {"supports": ("b068", "b082"), "overlaps": "joints"},
    )
    results: dict[str, Any] = {}
    for name, (src, options) in sources.items():
        if only and name not in only:
            continue
        try:
            results[name] = _measure(src, options, repeat)
        except Exception as exc:  # a version that refuses a design: record why
            results[name] = {"error": f"{type(exc).__name__}: {exc}"}
        r = results[name]
        print(name, r.get("error") or f"{len(r['pairs'])} contacts, {r['contacts_cpu_s']:.2f} s")
    out.write_text(json.dumps(results, indent=1))


def compare(before: Path, after: Path) -> None:
    """Print, per design, the contact time of both dumps and the pairs that differ."""
    a, b = json.loads(before.read_text()), json.loads(after.read_text())
    for name in a.keys() & b.keys():
        ra, rb = a[name], b[name]
        if "error" in ra or "error" in rb:
            print(f"{name}: before {ra.get('error', 'ok')}; after {rb.get('error', 'ok')}")
            continue
        pa, pb = set(ra["pairs"]), set(rb["pairs"])
        area = max(
            (abs(ra["pairs"][k]["area"] - rb["pairs"][k]["area"]) for k in pa & pb), default=0.0
        )
        print(
            f"{name}: {len(pa)} -> {len(pb)} contacts, lost {sorted(pa - pb)[:10]}, "
            f"new {sorted(pb - pa)[:10]}, largest area change {area:.2e} m²; ground "
            f"{'same' if ra['ground'] == rb['ground'] else 'DIFFERS'}; time "
            f"{ra['contacts_cpu_s']:.2f} -> {rb['contacts_cpu_s']:.2f} s CPU"
        )


def main(argv: list[str] | None = None) -> int:
    """Command line: ``--dump OUT`` or ``--compare BEFORE AFTER``."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--dump", type=Path)
    p.add_argument("--compare", type=Path, nargs=2)
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--only", nargs="*")
    args = p.parse_args(argv)
    if args.dump:
        dump(args.dump, args.repeat, args.only)
    if args.compare:
        compare(*args.compare)
    return 0


if __name__ == "__main__":
    sys.exit(main())
