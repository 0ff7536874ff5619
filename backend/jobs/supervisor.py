"""The supervisor: runs one claimed job in a child process and writes what it reports.

It is the only writer of a running job. Steps and events are stored as they arrive, with the
lease renewed in the same transaction (so storing is the heartbeat); ``progress`` events are
coalesced to one per ``progress_seconds``. On cancel the child first gets the cancel file
(the engine's cancel token), then SIGKILL after ``cancel_grace_seconds``. A child that dies
without a result (SIGKILL, a crash, out of memory) gives the job back to the queue, and the
next run resumes from the stored steps; an engine error or a bad design fails the job, since
running it again would fail again.
"""

from __future__ import annotations

import collections
import contextlib
import json
import logging
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import IO, Any

from pydantic import ValidationError

from backend.jobs.protocol import ERROR, RESULT, ChildSpec
from backend.jobs.tempdirs import job_folder
from backend.schemas.designs import DesignOptions
from backend.services.designs import load_options
from backend.services.queue import Claim, JobInput, JobQueue, plan_outcome
from backend.settings import Settings
from backend.store import models as m
from planner.events import BACKTRACK, SUBGOAL_SOLVED
from planner.plan import Plan, PlanStep, PlanSummary

log = logging.getLogger(__name__)

#: Lines of the child's stderr kept to explain a crash.
STDERR_TAIL = 40

_IDLE = object()


def describe_exit(rc: int) -> str:
    """``exit code 1`` or ``signal SIGKILL``."""
    if rc < 0:
        try:
            return f"signal {signal.Signals(-rc).name}"
        except ValueError:
            return f"signal {-rc}"
    return f"exit code {rc}"


def resume_plan(inp: JobInput) -> Plan | None:
    """The partial plan of the stored steps, from which the engine continues (None if none)."""
    if not inp.steps:
        return None
    steps = [PlanStep.model_validate_json(t) for t in inp.steps]
    # The horizon, the elements set aside and their retries come from the events: the engine
    # continues from them, not only from the steps (see backend.services.runstate).
    run = {"planning_seconds": 0.0, **inp.run}
    summary = PlanSummary.model_validate(
        {
            **run,
            "parts_total": inp.elements,
            "parts_placed": len(steps),
            "construction_seconds": sum(st.duration for st in steps),
        }
    )
    return Plan(
        design_name=inp.design_name,
        design_hash=inp.design_hash,
        parameters=inp.params,
        steps=steps,
        summary=summary,
        status="partial",
    )


class _Child:
    """A started child, its reader threads and its last stderr lines."""

    def __init__(self, spec_path: Path, job_id: int) -> None:
        self.lines: queue.Queue[dict[str, Any] | None] = queue.Queue()
        self.tail: collections.deque[str] = collections.deque(maxlen=STDERR_TAIL)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "backend.jobs.child", str(spec_path)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            # Its own process group: a kill reaches whatever the engine starts, and a ^C on
            # the server's terminal does not reach the child before the supervisor decides.
            start_new_session=True,
        )
        self.job_id = job_id
        assert self.proc.stdout is not None and self.proc.stderr is not None
        threading.Thread(target=self._read_out, args=(self.proc.stdout,), daemon=True).start()
        threading.Thread(target=self._read_err, args=(self.proc.stderr,), daemon=True).start()

    def _read_out(self, stream: IO[bytes]) -> None:
        try:
            for raw in stream:
                try:
                    item = json.loads(raw)
                except ValueError:
                    log.warning("job %d: not a protocol line: %r", self.job_id, raw[:200])
                    continue
                if isinstance(item, dict):
                    self.lines.put(item)
        finally:
            self.lines.put(None)

    def _read_err(self, stream: IO[bytes]) -> None:
        for raw in stream:
            line = raw.decode("utf-8", "replace").rstrip()
            self.tail.append(line)
            log.debug("job %d child: %s", self.job_id, line)

    def kill(self) -> None:
        """SIGKILL the child's process group (nothing once the child has been reaped)."""
        if self.proc.returncode is not None:
            return
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, signal.SIGKILL)


class Supervisor:
    """Runs claimed jobs for one worker slot; ``stop`` set means the worker shuts down."""

    def __init__(
        self, queue_: JobQueue, settings: Settings, stop: threading.Event | None = None
    ) -> None:
        self.queue = queue_
        self.settings = settings
        self.stop = stop or threading.Event()

    def _spec(self, folder: Path, inp: JobInput) -> Path:
        design = folder / ("design" + Path(inp.filename).suffix.lower()[:10])
        design.write_bytes(inp.data)
        resume = resume_plan(inp)
        resume_path = None
        if resume is not None:
            resume_path = folder / "resume.json"
            resume_path.write_text(resume.to_json(), encoding="utf-8")
        options = load_options(
            DesignOptions.model_validate(inp.options), self.settings, inp.filename
        )
        spec = ChildSpec(
            job_id=inp.job_id,
            engine=self.settings.engine,
            design=str(design),
            load_options=options,
            params=inp.params,
            resume=None if resume_path is None else str(resume_path),
            result=str(folder / "plan.json"),
            cancel_file=str(folder / "cancel"),
            compile_dir=self.settings.nlp_cache,
            blas_threads=self.settings.job_blas_threads,
        )
        path = folder / "spec.json"
        path.write_text(spec.model_dump_json(), encoding="utf-8")
        return path

    def run(self, claim: Claim) -> str:
        """Run the job to its end; returns what became of it (a job status, or lost/released)."""
        inp = self.queue.job_input(claim)
        with job_folder(claim.job_id) as folder:
            child = _Child(self._spec(folder, inp), claim.job_id)
            try:
                return self._follow(claim, child, folder)
            finally:
                child.kill()
                child.proc.wait()

    def _follow(self, claim: Claim, child: _Child, folder: Path) -> str:
        s = self.settings
        events: list[dict[str, Any]] = []
        steps: list[PlanStep] = []
        progress: dict[str, Any] | None = None
        result: dict[str, Any] | None = None
        error: dict[str, Any] | None = None
        next_beat = time.monotonic() + s.heartbeat_seconds
        last_progress = 0.0
        cancelled_at: float | None = None
        stopping = False
        lost = False
        while True:
            timeout = max(0.0, min(next_beat - time.monotonic(), s.progress_seconds or 1.0))
            try:
                item: Any = child.lines.get(timeout=timeout)
            except queue.Empty:
                item = _IDLE
            if item is None:
                break
            if item is not _IDLE:
                kind = item.get("type")
                if kind == RESULT:
                    result = item
                elif kind == ERROR:
                    error = item
                elif kind == "progress":
                    progress = item
                else:
                    if progress is not None:
                        # Keep the stream in the child's order: pending progress goes first.
                        events.append(progress)
                        progress = None
                    try:
                        events.append(self._event(item, steps))
                    except ValidationError as exc:
                        error = {
                            "type": ERROR,
                            "code": "engine-protocol",
                            "detail": f"the engine reported a step not in montage.plan/1: {exc}",
                        }
                        child.kill()
            now = time.monotonic()
            if progress is not None and now - last_progress >= s.progress_seconds:
                events.append(progress)
                progress, last_progress = None, now
            if events or steps or now >= next_beat:
                lease = self._record(claim, events, steps)
                if lease is not None:
                    events, steps = [], []
                    next_beat = now + s.heartbeat_seconds
                    if not lease.held:
                        log.warning("job %d: lease lost, stopping the child", claim.job_id)
                        lost = True
                        child.kill()
                    elif lease.cancel and cancelled_at is None:
                        log.info("job %d: cancel requested", claim.job_id)
                        (folder / "cancel").touch()
                        cancelled_at = now
            if cancelled_at is not None and now - cancelled_at > s.cancel_grace_seconds:
                child.kill()
            if self.stop.is_set() and not stopping:
                stopping = True
                child.kill()
        rc = child.proc.wait()
        if progress is not None:
            events.append(progress)
        if lost:
            return "lost"
        if (events or steps) and not self.queue.record(claim, events, steps).held:
            return "lost"
        return self._conclude(claim, child, folder, rc, result, error, cancelled_at, stopping)

    def _event(self, item: dict[str, Any], steps: list[PlanStep]) -> dict[str, Any]:
        if item.get("type") == BACKTRACK:
            # The run went back: the steps from `keep` on are undone (those stored already are
            # deleted with this event, in JobQueue.record).
            keep = int(item["keep"])
            steps[:] = [st for st in steps if st.order < keep]
            return item
        if item.get("type") != SUBGOAL_SOLVED or not isinstance(item.get("steps"), list):
            return item
        new = [PlanStep.model_validate(st) for st in item["steps"]]
        steps.extend(new)
        # The stream carries which steps were solved; the steps themselves are read from the
        # plan endpoints, so the event table does not hold every trajectory twice.
        return {**item, "steps": [{"order": st.order, "element": st.element} for st in new]}

    def _record(self, claim: Claim, events: list[dict[str, Any]], steps: list[PlanStep]) -> Any:
        try:
            return self.queue.record(claim, events, steps)
        except Exception:
            # The store is busy or down: keep what we have and try again at the next beat.
            log.exception("job %d: could not store progress", claim.job_id)
            return None

    def _conclude(
        self,
        claim: Claim,
        child: _Child,
        folder: Path,
        rc: int,
        result: dict[str, Any] | None,
        error: dict[str, Any] | None,
        cancelled_at: float | None,
        stopping: bool,
    ) -> str:
        plan_path = folder / "plan.json"
        if result is not None and rc == 0 and plan_path.exists():
            plan = Plan.from_json(plan_path.read_bytes())
            status, failure = plan_outcome(plan, cancelled=cancelled_at is not None)
            self.queue.finish(claim, status, plan=plan, error=failure)
            return status
        if cancelled_at is not None:
            self.queue.finish(claim, m.CANCELLED)
            return m.CANCELLED
        if stopping:
            self.queue.release(claim, "the worker stopped", count_attempt=False)
            return "released"
        if error is not None:
            problem = {k: v for k, v in error.items() if k != "type"}
            self.queue.finish(claim, m.FAILED, error=problem)
            return m.FAILED
        tail = " | ".join(list(child.tail)[-5:])
        reason = f"the planning process ended with {describe_exit(rc)}" + (
            f" ({tail})" if tail else ""
        )
        return self.queue.release(claim, reason[:2000]) or "lost"
