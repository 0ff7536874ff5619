"""``montage report`` and ``montage export``: a plan's report (PDF or HTML) and its exports.

Exit codes as the rest of ``montage``: 0 success, 1 the input is bad (the message says what
and where), 2 usage error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from planner.errors import DesignError

#: Export formats by file suffix, when ``--format`` is not given.
FORMATS = {".glb": "gltf", ".gltf": "gltf", ".csv": "csv", ".json": "json"}


class _RefusedError(Exception):
    """Bad input; the message is for the user (exit code 1)."""


def _plan(path: str) -> Any:
    from pydantic import ValidationError

    from planner.plan import Plan

    try:
        return Plan.from_json(Path(path).read_bytes())
    except OSError as exc:
        raise _RefusedError(f"cannot read the plan: {exc}") from exc
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        raise _RefusedError(f"{path} is not a montage.plan/1 file: {where}: {err['msg']}") from exc


def _design(plan: Any, given: str | None, plan_path: str) -> Any:
    from planner.design import load_design

    source = given or plan.parameters.get("design")
    if not source:
        raise _RefusedError(
            f"{plan_path} does not say where its design is: give it with --design FILE"
        )
    try:
        design = load_design(source)
    except DesignError as exc:
        raise _RefusedError(f"invalid design {source}: {exc}") from exc
    if plan.design_hash and design.content_hash and plan.design_hash != design.content_hash:
        raise _RefusedError(
            f"{plan_path} is a plan of another design (hash {plan.design_hash[:12]}, "
            f"{source} has {design.content_hash[:12]})"
        )
    return design


def cmd_report(args: argparse.Namespace) -> int:
    """``montage report PLAN [--design FILE] -o FILE``: the report, PDF or HTML by suffix."""
    from planner.report import ReportError, render_html, render_pdf

    out = Path(args.output)
    if out.suffix.lower() not in (".pdf", ".html", ".htm"):
        print(f"{out}: the report is written as .pdf or .html", file=sys.stderr)
        return 2
    try:
        plan = _plan(args.plan)
        design = _design(plan, args.design, args.plan)
    except _RefusedError as exc:
        print(exc, file=sys.stderr)
        return 1
    try:
        if out.suffix.lower() == ".pdf":
            out.write_bytes(render_pdf(plan, design))
        else:
            out.write_text(render_html(plan, design), encoding="utf-8")
    except ReportError as exc:
        print(exc, file=sys.stderr)
        return 1
    print(f"wrote {out}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    """``montage export PLAN [--design FILE] --format gltf|csv|json -o FILE``."""
    from planner.export import sequence_csv, write_gltf

    out = Path(args.output)
    fmt = args.format or FORMATS.get(out.suffix.lower())
    if fmt is None:
        print(f"{out}: say --format gltf, csv or json", file=sys.stderr)
        return 2
    try:
        plan = _plan(args.plan)
        if fmt == "gltf":
            write_gltf(plan, _design(plan, args.design, args.plan), out)
        elif fmt == "csv":
            out.write_text("".join(sequence_csv(plan.steps)), encoding="utf-8")
        else:
            out.write_text(plan.to_json(), encoding="utf-8")
    except _RefusedError as exc:
        print(exc, file=sys.stderr)
        return 1
    print(f"wrote {out}")
    return 0


def add_commands(sub: Any) -> None:
    """Register ``report`` and ``export`` on an argparse subparsers object."""
    p = sub.add_parser("report", help="write a plan's report: PDF or HTML (by the suffix)")
    p.add_argument("plan", help="a montage.plan/1 JSON file")
    p.add_argument(
        "--design", help="the design the plan is of (unless the plan's parameters name it)"
    )
    p.add_argument("-o", "--output", required=True, help="the .pdf or .html to write")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser(
        "export", help="export a plan: animated glTF, the sequence as CSV, or the plan JSON"
    )
    p.add_argument("plan", help="a montage.plan/1 JSON file")
    p.add_argument("--design", help="the design the plan is of (needed for glTF)")
    p.add_argument(
        "--format",
        choices=["gltf", "csv", "json"],
        help="what to write (default: by the suffix; .glb is binary glTF)",
    )
    p.add_argument("-o", "--output", required=True, help="the file to write")
    p.set_defaults(func=cmd_export)
