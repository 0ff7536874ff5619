"""The planning child: ``python -m backend.jobs.child SPEC.json`` (see :mod:`.protocol`).

It is a separate process because the engine is CPU-bound and holds the GIL (OMPL's solve does),
which would stall the API's event loop, and because killing a process is the one cancel that
always works. It reads nothing from the store: its supervisor gave it the design file, the
parameters and the steps stored so far, and writes everything it reports.
"""

from __future__ import annotations

import importlib
import json
import os
import sys
import threading
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from backend.jobs.protocol import ERROR, RESULT, ChildSpec

#: Seconds between checks that the supervisor is still alive.
ORPHAN_CHECK_SECONDS = 1.0


class Channel:
    """The protocol stream: the real stdout, kept away from anything else that prints.

    fd 1 is pointed at stderr, so that the engine's libraries (OMPL logs to stdout from C++)
    cannot break the JSON lines; the protocol writes to a duplicate of the original fd 1.
    """

    def __init__(self) -> None:
        self._out: IO[str] = os.fdopen(os.dup(1), "w", buffering=1, encoding="utf-8")
        os.dup2(2, 1)
        sys.stdout = sys.stderr
        self._lock = threading.Lock()

    def send(self, event: dict[str, Any]) -> None:
        """Write one event as a JSON line (thread-safe: the engine may report from threads)."""
        line = json.dumps(event, separators=(",", ":"), allow_nan=False, default=str)
        with self._lock:
            self._out.write(line + "\n")
            self._out.flush()


def _watch_parent() -> None:
    # If the supervisor dies (SIGKILL of the server), exit rather than plan for nobody.
    parent = os.getppid()
    while True:
        time.sleep(ORPHAN_CHECK_SECONDS)
        if os.getppid() != parent:
            os._exit(3)


def _engine(spec: str) -> Callable[..., Any]:
    module, _, name = spec.partition(":")
    fn: Callable[..., Any] = getattr(importlib.import_module(module), name or "plan_design")
    return fn


def run(spec: ChildSpec, channel: Channel) -> int:
    """Load the design, call the engine, report; returns the exit code."""
    import planner
    from planner.nlp.komo import set_blas_threads
    from planner.plan import Plan

    try:
        engine = _engine(spec.engine)
    except (ImportError, AttributeError) as exc:
        channel.send(
            {
                "type": ERROR,
                "code": "engine-missing",
                "detail": f"the planning engine {spec.engine} is not available: {exc}",
            }
        )
        return 2
    try:
        design = planner.load_design(Path(spec.design).read_bytes(), **spec.load_options)
    except planner.DesignError as exc:
        channel.send({"type": ERROR, **exc.to_problem()})
        return 2
    resume = Plan.from_json(Path(spec.resume).read_bytes()) if spec.resume else None
    cancel_file = Path(spec.cancel_file)
    set_blas_threads(spec.blas_threads)
    options = {"compile_dir": spec.compile_dir} if spec.compile_dir else {}
    try:
        plan = engine(
            design,
            dict(spec.params),
            on_event=channel.send,
            resume=resume,
            cancel=cancel_file.exists,
            **options,
        )
    except Exception as exc:
        channel.send(
            {
                "type": ERROR,
                "code": "engine-error",
                "detail": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(limit=20),
            }
        )
        return 1
    if not isinstance(plan, Plan):
        plan = Plan.model_validate(plan)
    tmp = Path(spec.result + ".tmp")
    tmp.write_text(plan.to_json(), encoding="utf-8")
    tmp.replace(spec.result)
    channel.send({"type": RESULT, "status": plan.status, "steps": len(plan.steps)})
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the child process."""
    import logging

    args = sys.argv[1:] if argv is None else argv
    channel = Channel()
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(levelname)s %(message)s")
    threading.Thread(target=_watch_parent, name="orphan-watch", daemon=True).start()
    spec = ChildSpec.model_validate_json(Path(args[0]).read_bytes())
    return run(spec, channel)


if __name__ == "__main__":
    sys.exit(main())
