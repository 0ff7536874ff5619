"""The ``montage`` command line: validate designs, make samples, print schemas.

Exit codes: 0 success, 1 the input is bad (the message says what and where), 2 usage error;
``montage plan`` also: 3 the plan is partial (some parts not placed), 4 it failed (none
placed), 5 it was cancelled (Ctrl-C) — see :data:`PLAN_EXIT_CODES`.

An edge of the planner: the one module of ``planner/`` that reads environment variables
(:func:`nlp_cache`, :func:`blas_threads`); the engine is told their values.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from planner.errors import DesignError

#: When this environment variable names a directory, the NLPs (P_pose, P_seq, P_full) are
#: compiled to machine code there on first use (C, by the system's compiler; minutes per
#: NLP shape, once per machine) and loaded from there afterwards. Compiled solves are not
#: reliably faster than CasADi's virtual machine (it depends on the machine and compiler;
#: docs/performance.md, Compiled NLPs), and the first use costs minutes, so it is off unless
#: set.
NLP_CACHE_ENV = "MONTAGE_NLP_CACHE"

#: Threads of the BLAS under IPOPT's MUMPS (:data:`planner.nlp.komo.BLAS_THREADS` unless set).
BLAS_THREADS_ENV = "MONTAGE_BLAS_THREADS"

#: OpenBLAS's own thread count: set by the user, and :data:`BLAS_THREADS_ENV` not, it stands.
OPENBLAS_THREADS_ENV = "OPENBLAS_NUM_THREADS"


#: ``montage plan``'s exit code by outcome (:mod:`planner.outcome`): 0 only when every part
#: is placed, so a script can tell a partial plan from a failed one.
PLAN_EXIT_CODES = {
    "complete": 0,
    "complete_with_supports": 0,
    "partial": 3,
    "failed": 4,
    "cancelled": 5,
}

PLAN_EPILOG = (
    "exit codes: 0 complete (with or without temporary supports), 1 bad input, 2 usage "
    "error, 3 partial (some parts not placed), 4 failed (no part placed), 5 cancelled"
)


def nlp_cache(environ: Mapping[str, str] | None = None) -> str | None:
    """The directory :data:`NLP_CACHE_ENV` names in ``environ`` (default: this process's
    environment), or None: where :func:`planner.run.plan_design` compiles the NLPs."""
    env = os.environ if environ is None else environ
    return env.get(NLP_CACHE_ENV) or None


def blas_threads(environ: Mapping[str, str] | None = None) -> int | None:
    """The BLAS threads ``environ`` (default: this process's environment) asks for, as
    :func:`planner.nlp.komo.set_blas_threads` takes them (None: OpenBLAS's own count)."""
    from planner.nlp.komo import blas_threads_for

    env = os.environ if environ is None else environ
    requested = env.get(BLAS_THREADS_ENV)
    return blas_threads_for(int(requested) if requested else None, OPENBLAS_THREADS_ENV in env)


def _progress_bar(enabled: bool) -> Callable[[str, int, int], None] | None:
    """A tqdm progress callback ``(stage, done, total)``, or None when not on a terminal."""
    if not enabled:
        return None
    from tqdm import tqdm

    bars: dict[str, Any] = {}

    def update(stage: str, done: int, total: int) -> None:
        bar = bars.get(stage)
        if bar is None:
            bar = bars[stage] = tqdm(total=total, desc=stage, unit="", leave=False, file=sys.stderr)
        bar.n = done
        bar.refresh()
        if done >= total:
            bar.close()

    return update


def _print_summary(s: dict[str, Any]) -> None:
    lo, hi = s["bbox_min"], s["bbox_max"]
    size = [round(h - lo_, 3) for lo_, h in zip(lo, hi, strict=True)]
    print(f"design     {s['name']}  ({s['format']})")
    print(
        f"elements   {s['elements']}   supports {s['supports']} "
        f"({s['on_ground']} on the ground, {s['marked_supports']} marked)"
    )
    print(f"mass       {s['total_mass_kg'] / 1000:.3f} t")
    print(f"bounds     {lo} .. {hi} m   (size {size} m)")
    print(
        f"contacts   {s['contacts']} ({s['joints']} joints), area {s['contact_area_m2']:.3f} m², "
        f"model {s['joint_model']}, μ = {s['friction']}"
    )
    print(
        f"graph      {s['components']} component(s), largest {s['largest_component']}, "
        f"{s['components_with_support']} with a support; degree min {s['degree_min']} / "
        f"mean {s['degree_mean']} / max {s['degree_max']}"
    )
    if s["isolated"]:
        print(f"isolated   {', '.join(s['isolated'][:20])}")
    t = s["tolerances"]
    print(
        f"tolerances plane {t['plane_tolerance_mm']:g} mm, angle {t['angle_tolerance_deg']:.1f}°, "
        f"area {t['min_area_cm2']:g} cm², width {t['min_width_mm']:g} mm, cover "
        f"{t['min_cover']:.0%}, overlap {t['overlap_tolerance_mm']:g} mm"
    )
    for a in s.get("assumed", []):
        print(f"assumed    {a['parameter']} = {a['value']}: {a['why']}")
    if s["overlaps"]:
        overlaps = s["overlaps"]
        print(
            f"overlaps   {len(overlaps)} contact(s) overlap, deepest "
            f"{overlaps[0]['depth_mm']:.1f} mm: "
            + _pairs([(o["a"], o["b"], f"{o['depth_mm']:.1f} mm") for o in overlaps])
        )
    _print_contact_list(s["contact_list"])
    for w in s["warnings"]:
        print(f"warning    {w}")


def _pairs(items: Sequence[tuple[str, ...]], limit: int = 20) -> str:
    """Pairs ``(a, b[, note])`` in words, the first ``limit`` of them."""
    words = [f"{i[0]!r}–{i[1]!r}" + (f" {i[2]}" if len(i) > 2 else "") for i in items[:limit]]
    more = f" and {len(items) - limit} more (--json lists all)" if len(items) > limit else ""
    return ", ".join(words) + more


def _print_contact_list(c: dict[str, Any] | None) -> None:
    """The file's own contact list against the geometry's, when the file has one."""
    if c is None:
        return
    if c["agrees"]:
        print(f"file list  {c['listed']} contacts: the geometry finds the same pairs")
        return
    print(
        f"file list  {c['listed']} contacts, the geometry finds {c['found']}; the graph is the "
        f"{c['used']}'s"
    )
    for key, words in (
        ("only_in_file", "listed, not found"),
        ("only_in_geometry", "found, not listed"),
        ("loosened", "found at looser tolerances"),
        ("left_out", "left out"),
    ):
        if c[key]:
            print(f"           {words} ({len(c[key])}): {_pairs([tuple(p) for p in c[key]])}")


def _design_options(args: argparse.Namespace) -> dict[str, Any]:
    """The loader's keywords of the design-parameter flags (a ValueError names the flag)."""
    from planner.formats.params import from_arguments

    return from_arguments(args).load_options()


def cmd_validate(args: argparse.Namespace) -> int:
    """``montage validate FILE``: load, check and summarise a design."""
    from planner.design import load_design

    try:
        options = _design_options(args)
    except ValueError as exc:
        print(f"invalid: {exc}", file=sys.stderr)
        return 2
    options["progress"] = _progress_bar(sys.stderr.isatty() and not args.json)
    try:
        design = load_design(args.file, **options)
    except DesignError as exc:
        if args.json:
            print(json.dumps({"valid": False, "error": exc.to_problem()}, indent=1))
        else:
            print(f"invalid: {exc}", file=sys.stderr)
        return 1
    summary = design.summary()
    if args.json:
        print(json.dumps({"valid": True, "summary": summary}, indent=1))
    else:
        _print_summary(summary)
    return 0


def cmd_schema(args: argparse.Namespace) -> int:
    """``montage schema design|plan|robots``: print a published JSON Schema."""
    from planner.formats.schema import design_json_schema
    from planner.plan import plan_json_schema
    from planner.robots.schema import fleet_json_schema

    schemas: dict[str, Callable[[], dict[str, Any]]] = {
        "design": design_json_schema,
        "plan": plan_json_schema,
        "robots": fleet_json_schema,
    }
    print(json.dumps(schemas[args.name](), indent=1))
    return 0


def cmd_samples(args: argparse.Namespace) -> int:
    """``montage samples NAME [--param VALUE] -o FILE``: generate a sample bundle."""
    from planner.samples import SAMPLES, SampleParameterError, generate_bundle

    if args.name not in SAMPLES:
        print(f"unknown sample {args.name!r}; choose from {', '.join(SAMPLES)}", file=sys.stderr)
        return 2
    params: dict[str, Any] = {}
    for item in args.param or []:
        key, _, value = item.partition("=")
        try:
            params[key.replace("-", "_")] = json.loads(value)
        except json.JSONDecodeError:
            params[key.replace("-", "_")] = value
    try:
        generate_bundle(args.name, Path(args.output), **params)
    except (TypeError, SampleParameterError) as exc:
        known = ", ".join(p.name for p in SAMPLES[args.name].parameters())
        print(f"bad parameter for {args.name}: {exc} (parameters: {known})", file=sys.stderr)
        return 2
    print(f"wrote {args.output}")
    return 0


def cmd_plan(args: argparse.Namespace) -> int:
    """``montage plan DESIGN -o PLAN``: plan a design and write ``montage.plan/1`` JSON."""
    from planner.checkpoint import CheckpointWriter, partial_plan, read_events
    from planner.design import load_design
    from planner.events import (
        BACKTRACK,
        SUBGOAL_FAILED,
        EventDict,
        Resumed,
        SetAside,
        SubgoalSolved,
    )
    from planner.nlp.komo import set_blas_threads
    from planner.outcome import plan_outcome
    from planner.run import PlannerParams, plan_design

    try:
        options = _design_options(args)
    except ValueError as exc:
        print(f"invalid: {exc}", file=sys.stderr)
        return 2
    try:
        design = load_design(args.design, **options)
    except DesignError as exc:
        print(f"invalid: {exc}", file=sys.stderr)
        return 1
    for a in design.assumed:
        print(f"assumed: {a.parameter} = {a.value}: {a.why}", file=sys.stderr)
    resume = None
    if args.resume:
        resume = partial_plan(read_events(Path(args.resume)))
        if resume.design_hash != design.content_hash:
            print(f"{args.resume} is a checkpoint of another design", file=sys.stderr)
            return 1
    params = PlannerParams(
        stability=args.stability,
        n_max=args.n_max,
        t_subgoal=args.t_subgoal,
        time_limit_s=args.t_total,
        paths=not args.no_paths,
        look_ahead=not args.no_look_ahead,
        seed=args.seed,
    )
    total = len(design.elements)
    bar = _progress_bar(sys.stderr.isatty())
    ckpt_path = Path(args.checkpoint or f"{args.output}.ckpt")
    checkpoint = CheckpointWriter(ckpt_path, design.name, design.content_hash, params.model_dump())
    if resume is not None:  # carry the resumed run over into the new checkpoint
        subgoals = sorted({s.subgoal for s in resume.steps})
        for g, n_h in zip(subgoals, resume.summary.horizon, strict=False):
            steps = tuple(s.model_dump() for s in resume.steps if s.subgoal == g)
            checkpoint(SubgoalSolved(n_h=n_h, steps=steps).to_dict())
        failures = tuple(resume.summary.failures)
        elapsed = resume.summary.planning_seconds
        checkpoint(SetAside(failures=failures, elapsed=elapsed).to_dict())
        backtracks = tuple(resume.summary.backtracks)
        checkpoint(Resumed(retries=resume.summary.retries, backtracks=backtracks).to_dict())

    def on_event(event: EventDict) -> None:
        checkpoint(event)
        kind = event["type"]
        if bar is not None and "parts_placed" in event:
            bar("placed", int(event["parts_placed"]), total)
        if kind == SUBGOAL_FAILED:
            print(f"subgoal {event['subgoal']} failed: {event['reason']}", file=sys.stderr)
        elif kind == BACKTRACK:
            print(f"going back {event['undone']} steps: {event['reason']}", file=sys.stderr)

    # Ctrl-C (or SIGTERM) stops the run within about a second through its cancel token, and
    # the plan placed so far is written (and the checkpoint kept, for --resume); a second
    # Ctrl-C aborts at once.
    stop = threading.Event()

    def on_signal(signum: int, frame: object) -> None:
        if stop.is_set():
            signal.signal(signal.SIGINT, signal.default_int_handler)
            raise KeyboardInterrupt
        stop.set()
        # os.write, not print: the signal may arrive while the main thread writes to stderr.
        os.write(2, b"\nstopping: writing the plan placed so far (Ctrl-C again to abort)\n")

    previous = {
        sig: signal.signal(sig, on_signal)
        for sig in (signal.SIGINT, signal.SIGTERM)
        if signal.getsignal(sig) is not signal.SIG_IGN  # started to ignore it (a script's &)
    }
    set_blas_threads(blas_threads())
    try:
        plan = plan_design(
            design,
            params,
            on_event=on_event,
            resume=resume,
            cancel=stop.is_set,
            compile_dir=nlp_cache(),
        )
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    Path(args.output).write_text(plan.to_json())
    s = plan.summary
    outcome = plan_outcome(plan)
    print(
        f"{outcome.words} in {s.planning_seconds:.1f} s "
        f"({s.subgoals} subgoals); construction {s.construction_seconds / 3600:.2f} h; "
        f"restarts {s.restarts_percent:.1f} %, RRT {s.rrt_percent:.1f} %"
    )
    for told in s.diagnoses:
        print(
            f"not placed: {told['words']}\n  change: {told['remedy']}\n  detail: {told['detail']}"
        )
    if s.needs_support:
        print(f"needs temporary support: {', '.join(s.needs_support)}")
    print(f"wrote {args.output}")
    return PLAN_EXIT_CODES[outcome.kind]


def cmd_verify(args: argparse.Namespace) -> int:
    """``montage verify PLAN [--design FILE]``: replay a plan with exact geometry (0: sound)."""
    from planner.design import load_design
    from planner.plan import Plan
    from planner.verify import VerifyConfig, verify_plan

    plan = Plan.from_json(Path(args.plan).read_bytes())
    source = args.design or plan.parameters.get("design")
    if not source:
        print("the plan does not name its design file: pass --design FILE", file=sys.stderr)
        return 2
    try:
        options = _design_options(args)
    except ValueError as exc:
        print(f"invalid: {exc}", file=sys.stderr)
        return 2
    try:
        design = load_design(source, **options)
    except DesignError as exc:
        print(f"invalid: {exc}", file=sys.stderr)
        return 1
    if plan.design_hash and plan.design_hash != design.content_hash:
        print(f"warning: {source} is not the design the plan was made for", file=sys.stderr)
    config = VerifyConfig(max_step=args.max_step)
    report = verify_plan(plan, design, config=config, gltf=args.gltf)
    if args.json:
        doc = {
            "ok": report.ok,
            "states": report.states,
            "steps": report.steps,
            "violations": [v.__dict__ | {"bodies": list(v.bodies)} for v in report.violations],
            "notes": list(report.notes),
        }
        print(json.dumps(doc, indent=1))
    else:
        print(report.summary())
    return 0 if report.ok else 1


def add_commands(sub: Any) -> None:
    """Register the engine's subcommands on an argparse subparsers object."""
    from planner.formats.params import add_arguments as add_design_arguments

    p = sub.add_parser("validate", help="check a design and print its figures or its errors")
    p.add_argument(
        "file", help="a bundle (.zip or folder), .glb/.gltf, .3dm, .ifc or COMPAS assembly .json"
    )
    add_design_arguments(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser(
        "plan", help="plan a design: order and motions of every element", epilog=PLAN_EPILOG
    )
    p.add_argument("design", help="a bundle, .glb/.gltf or .3dm file")
    p.add_argument("-o", "--output", required=True, help="the plan JSON to write")
    p.add_argument(
        "--stability", choices=["neighbors", "statics"], default="neighbors", help="ψ (§V-D.3)"
    )
    p.add_argument("--resume", help="a checkpoint (PLAN.ckpt) of an interrupted run")
    p.add_argument("--checkpoint", help="where to write the checkpoint (default: PLAN.ckpt)")
    p.add_argument("--n-max", type=int, default=1, help="largest horizon n_h")
    p.add_argument("--t-subgoal", type=float, default=60.0, help="budget per subgoal, s")
    p.add_argument("--t-total", type=float, default=None, help="budget of the run, s")
    p.add_argument("--no-paths", action="store_true", help="switching configurations only")
    p.add_argument(
        "--no-look-ahead",
        action="store_true",
        help="do not defer orders that shut a nearby part in (planner.bounds.wayin)",
    )
    p.add_argument("--seed", type=int, default=0)
    add_design_arguments(p)
    p.set_defaults(func=cmd_plan)

    from planner.report.cli import add_commands as add_report_commands

    add_report_commands(sub)

    p = sub.add_parser("verify", help="replay a plan with exact geometry and list its violations")
    p.add_argument("plan", help="a montage.plan/1 JSON file")
    p.add_argument("--design", help="the design it was made for (default: the plan's own)")
    p.add_argument("--max-step", type=float, default=0.01, help="largest motion between states, m")
    p.add_argument("--gltf", help="an animated glTF of the plan (montage export) to check too")
    p.add_argument("--json", action="store_true", help="print JSON")
    add_design_arguments(p)
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser("schema", help="print a JSON Schema")
    p.add_argument("name", choices=["design", "plan", "robots"])
    p.set_defaults(func=cmd_schema)

    p = sub.add_parser("samples", help="generate a sample design bundle")
    p.add_argument("name", help="pavilion, arch, wall or dome")
    p.add_argument("-o", "--output", required=True, help="the ZIP to write")
    p.add_argument(
        "-p", "--param", action="append", help="generator parameter, e.g. -p seed=3 (repeatable)"
    )
    p.set_defaults(func=cmd_samples)


def build_parser() -> argparse.ArgumentParser:
    """The ``montage`` argument parser."""
    parser = argparse.ArgumentParser(prog="montage", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    add_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``montage`` console script."""
    args = build_parser().parse_args(argv)
    code: int = args.func(args)
    return code


if __name__ == "__main__":
    sys.exit(main())
