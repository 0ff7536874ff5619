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


def dump(out: Path, repeat: int, only: list[str] | None, code: str | None = None) -> None:
    """Measure every design (or those in ``only``) and write the results to ``out``; ``code``
    names the version measured where it is no git checkout (an exported tree)."""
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
    doc = {"code": code or _code(), "machine": _machine(), "designs": results}
    out.write_text(json.dumps(doc, indent=1))


def _code() -> str | None:
    """The commit of the ``planner`` that is imported (which may be another checkout's)."""
    from _common import code_version

    import planner

    return code_version(Path(planner.__file__).resolve().parents[1])


def _machine() -> dict[str, Any]:
    from _common import machine

    return machine()


def compare(before: Path, after: Path, write: bool = False) -> None:
    """Print, per design, the contact time of both dumps and the pairs that differ; with
    ``write``, also write them side by side to ``bench/results/contacts.json``."""
    da, db = json.loads(before.read_text()), json.loads(after.read_text())
    a, b = da["designs"], db["designs"]
    rows: dict[str, Any] = {}
    for name in sorted(a.keys() & b.keys()):
        ra, rb = a[name], b[name]
        if "error" in ra or "error" in rb:
            print(f"{name}: before {ra.get('error', 'ok')}; after {rb.get('error', 'ok')}")
            rows[name] = {"before": ra.get("error", "ok"), "after": rb.get("error", "ok")}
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
        rows[name] = {
            "contacts": [len(pa), len(pb)],
            "lost": sorted(pa - pb),
            "new": sorted(pb - pa),
            "area_m2": [
                round(sum(v["area"] for v in ra["pairs"].values()), 3),
                round(sum(v["area"] for v in rb["pairs"].values()), 3),
            ],
            "pairs_whose_area_changed": sum(
                abs(ra["pairs"][k]["area"] - rb["pairs"][k]["area"]) > 1e-4 for k in pa & pb
            ),
            "ground_same": ra["ground"] == rb["ground"],
            "contacts_cpu_s": [ra["contacts_cpu_s"], rb["contacts_cpu_s"]],
        }
    if write:
        from _common import write as write_result

        doc = {
            "what": "contact detection, the same designs loaded by two versions (best of N, CPU)",
            "command": "PYTHONPATH=OLD python bench/contacts.py --dump B.json --code REV (OLD: "
            "git archive REV planner | tar -x -C OLD); python bench/contacts.py --dump A.json; "
            "python bench/contacts.py --compare B.json A.json --write",
            "before": {"code": da["code"], "machine": da["machine"]},
            "after": {"code": db["code"], "machine": db["machine"]},
            "designs": rows,
        }
        print(write_result("contacts", doc))


def main(argv: list[str] | None = None) -> int:
    """Command line: ``--dump OUT`` or ``--compare BEFORE AFTER``."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--dump", type=Path)
    p.add_argument("--compare", type=Path, nargs=2)
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--only", nargs="*")
    p.add_argument("--code", help="with --dump: the version measured, for an exported tree")
    p.add_argument("--write", action="store_true", help="with --compare: write the results file")
    args = p.parse_args(argv)
    if args.dump:
        dump(args.dump, args.repeat, args.only, args.code)
    if args.compare:
        compare(*args.compare, write=args.write)
    return 0


if __name__ == "__main__":
    sys.exit(main())
