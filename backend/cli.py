"""The ``montage`` command line with the service's commands: serve, worker, submit, import,
token.

``main`` builds the parser from the engine's commands (:func:`planner.cli.add_commands`) and
these (:func:`add_commands`); it is the console script's entry point, since the planner must
not import the backend.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

#: The sample a first visitor of ``montage serve`` can plan at once (in a source checkout).
DEFAULT_SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "pavilion-376.zip"


def _settings(args: argparse.Namespace, **fixed: Any) -> Any:
    from backend.settings import Settings

    given = {
        key: value
        for key in (
            "host",
            "port",
            "workers",
            "executor",
            "database_url",
            "data_dir",
            "auth",
            "broker_url",
        )
        if (value := getattr(args, key, None)) is not None
    }
    return Settings(**{**given, **fixed})


def _logging(level: str) -> None:
    logging.basicConfig(
        level=getattr(logging, level.upper(), logging.INFO),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )


def cmd_serve(args: argparse.Namespace) -> int:
    """``montage serve``: the API, the embedded workers and the pages on one port."""
    import uvicorn

    from backend.api import create_app
    from backend.settings import UnsafeSettingsError

    fixed: dict[str, Any] = {}
    if args.no_preload:
        fixed["preload"] = ()
    elif args.preload:
        fixed["preload"] = tuple(Path(p) for p in args.preload)
    elif "MONTAGE_PRELOAD" not in os.environ and DEFAULT_SAMPLE.is_file():
        fixed["preload"] = (DEFAULT_SAMPLE,)
    settings = _settings(args, **fixed)
    try:
        settings.check_safe()
    except UnsafeSettingsError as exc:
        print(f"refusing to serve: {exc}", file=sys.stderr)
        return 2
    _logging(args.log_level)
    print(
        f"Montage on http://{settings.host}:{settings.port}/  (API: /api, docs: /api/docs; "
        f"jobs: {settings.executor}, auth: {settings.auth})",
        flush=True,
    )
    config = uvicorn.Config(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        log_level=args.log_level.lower(),
        ws="websockets-sansio",
        timeout_graceful_shutdown=5,
    )
    uvicorn.Server(config).run()
    return 0


def cmd_worker(args: argparse.Namespace) -> int:
    """``montage worker``: a Celery worker running planning jobs from the shared store."""
    from backend.jobs.celery_app import run_worker

    settings = _settings(args, executor="celery")
    _logging(args.log_level)
    run_worker(settings, args.concurrency, args.log_level.upper())
    return 0


def cmd_token(args: argparse.Namespace) -> int:
    """``montage token ACCOUNT``: mint an API token (printed once); ``montage token revoke
    TOKEN``: revoke one."""
    from datetime import timedelta

    from backend.services.accounts import AccountService
    from backend.store import Store

    if args.account == "revoke" and not args.token:
        print("montage token revoke TOKEN: say which token", file=sys.stderr)
        return 2
    store = Store(_settings(args).url)
    store.migrate()
    accounts = AccountService(store)
    try:
        if args.account == "revoke":
            if not accounts.revoke(args.token):
                print("no such token, or revoked already", file=sys.stderr)
                return 1
            print("revoked")
            return 0
        days = args.expires_days
        print(
            accounts.create_token(
                args.account, args.label, None if days is None else timedelta(days=days)
            )
        )
        return 0
    finally:
        store.dispose()


def cmd_submit(args: argparse.Namespace) -> int:
    """``montage submit DESIGN --server URL``: upload, plan, follow, download."""
    from backend.client import ApiError, MontageClient
    from planner.formats.params import from_arguments

    params: dict[str, Any] = {"stability": args.stability, "n_max": args.n_max, "seed": args.seed}
    if args.time_limit is not None:
        params["time_limit_s"] = args.time_limit
    try:
        design_params = from_arguments(args)
    except ValueError as exc:
        print(f"invalid: {exc}", file=sys.stderr)
        return 2
    client = MontageClient(args.server, token=args.token or os.environ.get("MONTAGE_TOKEN"))
    try:
        design = client.upload(Path(args.design), params=design_params)
        print(f"design {design['id']}: {design['name']}, {design['elements']} elements")
        job = client.create_job(design["id"], params)
        print(f"job {job['id']} queued: {args.server.rstrip('/')}/api/jobs/{job['id']}")
        if not args.wait:
            return 0

        def show(seq: int, event: str, data: dict[str, Any]) -> None:
            if event in ("progress", "job_cancel_requested"):
                return
            placed = data.get("placed")
            extra = f" placed {placed}" if placed is not None else ""
            print(f"  [{seq}] {event}{extra}", flush=True)

        final = client.follow(job["id"], on_event=show)
        print(f"job {job['id']} {final['status']}")
        if args.output:
            Path(args.output).write_bytes(client.plan(job["id"]))
            print(f"wrote {args.output}")
        return 0 if final["status"] == "succeeded" else 1
    except ApiError as exc:
        print(f"refused ({exc.status}): {exc}", file=sys.stderr)
        return 1
    finally:
        client.close()


def cmd_import(args: argparse.Namespace) -> int:
    """``montage import PLAN --design-id N --server URL``: store a plan made by ``montage plan``
    as a finished job of design N, to review, compare and download like any other."""
    from backend.client import ApiError, MontageClient

    client = MontageClient(args.server, token=args.token or os.environ.get("MONTAGE_TOKEN"))
    try:
        job = client.import_plan(args.design_id, Path(args.plan))
    except ApiError as exc:
        print(f"refused ({exc.status}): {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"cannot read {args.plan}: {exc}", file=sys.stderr)
        return 1
    finally:
        client.close()
    print(f"job {job['id']} {job['status']}: {args.server.rstrip('/')}/api/jobs/{job['id']}")
    return 0


def _store_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--database-url", help="SQLAlchemy URL (default: sqlite under --data-dir)")
    p.add_argument("--data-dir", type=Path, help="folder of the default SQLite file (./var)")
    p.add_argument("--log-level", default="info", choices=["debug", "info", "warning", "error"])


def add_commands(sub: Any) -> None:
    """Register the service's subcommands on an argparse subparsers object."""
    from planner.formats.params import add_arguments as add_design_arguments

    p = sub.add_parser("serve", help="serve the API, the workers and the pages on one port")
    p.add_argument("--host", help="address to bind (127.0.0.1)")
    p.add_argument("--port", type=int, help="port (8000)")
    p.add_argument("--workers", type=int, help="planning jobs run at once (1)")
    p.add_argument("--executor", choices=["embedded", "celery", "none"])
    p.add_argument("--auth", choices=["local", "token"], help="local: one user, loopback only")
    p.add_argument("--broker-url", help="Celery broker with --executor celery")
    p.add_argument("--preload", action="append", help="design file to store at start")
    p.add_argument("--no-preload", action="store_true", help="do not store the bundled sample")
    _store_options(p)
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("worker", help="run planning jobs as a Celery worker (scale-out)")
    p.add_argument("--concurrency", type=int, default=1, help="jobs at once in this worker")
    p.add_argument("--broker-url", help="Celery broker (redis://127.0.0.1:6379/0)")
    _store_options(p)
    p.set_defaults(func=cmd_worker)

    p = sub.add_parser("token", help="create an API token for an account, or revoke one")
    p.add_argument("account", help="account name (created if new), or `revoke`")
    p.add_argument("token", nargs="?", help="with `revoke`: the token to revoke")
    p.add_argument("--label", default="", help="what the token is for")
    p.add_argument(
        "--expires-days", type=float, help="days until the token expires (default never)"
    )
    _store_options(p)
    p.set_defaults(func=cmd_token)

    p = sub.add_parser("submit", help="upload a design to a server, plan it, fetch the plan")
    p.add_argument("design", help="a bundle (.zip or folder), .glb/.gltf or .3dm")
    p.add_argument("--server", required=True, help="e.g. http://127.0.0.1:8000")
    p.add_argument("--token", help="API token (or MONTAGE_TOKEN)")
    p.add_argument("--stability", choices=["neighbors", "statics"], default="neighbors")
    p.add_argument("--n-max", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--time-limit", type=float, help="seconds for the whole run")
    add_design_arguments(p)
    p.add_argument("--wait", action="store_true", help="follow the job to its end")
    p.add_argument("-o", "--output", help="write the plan here (with --wait)")
    p.set_defaults(func=cmd_submit)

    p = sub.add_parser("import", help="store a plan made by `montage plan` as a job on a server")
    p.add_argument("plan", help="a montage.plan/1 JSON file")
    p.add_argument("--design-id", type=int, required=True, help="the stored design it is for")
    p.add_argument("--server", required=True, help="e.g. http://127.0.0.1:8000")
    p.add_argument("--token", help="API token (or MONTAGE_TOKEN)")
    p.set_defaults(func=cmd_import)


def build_parser() -> argparse.ArgumentParser:
    """The full ``montage`` parser: the engine's commands and the service's."""
    from planner import cli as planner_cli

    parser = argparse.ArgumentParser(prog="montage", description=planner_cli.__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    planner_cli.add_commands(sub)
    add_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``montage`` console script."""
    args = build_parser().parse_args(argv)
    code: int = args.func(args)
    return code


if __name__ == "__main__":
    sys.exit(main())
