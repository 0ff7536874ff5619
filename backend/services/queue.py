"""The job table as a queue: claim, lease and heartbeat, record progress, finish, requeue, reap.

Workers (embedded supervisor threads or Celery tasks) are the only callers. Every write after
the claim is fenced by the lease: it applies only while ``status = running`` and
``lease_owner`` is the caller, so a supervisor that lost its lease (the reaper requeued the job
and another worker took it) cannot write over its successor. Steps go in with
insert-or-ignore on (job, order): a resumed run that reports a step again stores nothing new.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import timedelta
from typing import Any, cast

from sqlalchemy import Table, bindparam, delete, func, select, update
from sqlalchemy.orm import Session

from backend.services.events import append_events
from backend.services.runstate import run_state
from backend.settings import Settings
from backend.store import Store
from backend.store import models as m
from planner.events import BACKTRACK
from planner.plan import Plan
from planner.plan import PlanStep as StepModel

log = logging.getLogger(__name__)

STEPS = cast(Table, m.PlanStep.__table__)


@dataclass(frozen=True)
class Claim:
    """A job a worker holds: its lease is renewed by :meth:`JobQueue.record`."""

    job_id: int
    owner: str
    attempt: int


@dataclass(frozen=True)
class JobInput:
    """What a child process needs to plan (and resume) a claimed job."""

    job_id: int
    design_id: int
    filename: str
    data: bytes
    options: dict[str, Any]
    params: dict[str, Any]
    design_name: str
    design_hash: str
    elements: int
    steps: list[str] = field(default_factory=list)
    """Stored steps as JSON text, in order: the partial plan a resumed run continues from."""
    run: dict[str, Any] = field(default_factory=dict)
    """The run's state beyond its steps (summary fields, :func:`.runstate.replay`)."""


@dataclass(frozen=True)
class Lease:
    """The answer to a heartbeat: whether the lease is still ours, and whether to cancel."""

    held: bool
    cancel: bool = False


def _progress(session: Session, job: m.Job, events: Sequence[dict[str, Any]]) -> dict[str, Any]:
    placed = session.scalar(select(func.count()).where(m.PlanStep.job_id == job.id)) or 0
    progress = dict(job.progress or {})
    total = int(progress.get("total") or 0)
    progress["placed"] = placed
    progress["fraction"] = round(min(placed / total, 1.0), 4) if total else 0.0
    for ev in events:
        for key in ("subgoal", "n_h"):
            if isinstance(ev.get(key), int) and not isinstance(ev.get(key), bool):
                progress[key] = ev[key]
        progress["last_event"] = ev.get("type")
    return progress


def _step_rows(job_id: int, steps: Sequence[StepModel]) -> list[dict[str, Any]]:
    now = m.utcnow()
    return [
        {
            "job_id": job_id,
            "step_order": st.order,
            "element": st.element,
            "subgoal": st.subgoal,
            "data": st.model_dump_json(),
            "created_at": now,
        }
        for st in steps
    ]


def plan_outcome(plan: Plan, *, cancelled: bool = False) -> tuple[str, dict[str, Any] | None]:
    """The job status a finished plan gives, and the error of a failed one.

    A complete or partial plan succeeds (the plan keeps its own status), a failed one fails
    with the reasons of its failures, a cancelled one (or any, when ``cancelled``) is cancelled.
    """
    if cancelled or plan.status == "cancelled":
        return m.CANCELLED, None
    if plan.status != "failed":
        return m.SUCCEEDED, None
    # In words, parts failing alike said once; each failure's detail and remedy are the plan's.
    reasons = " ".join(str(g["words"]) for g in plan.summary.diagnoses)
    return m.FAILED, {"code": "planning-failed", "detail": reasons or "the run failed"}


def store_plan(store: Store, s: Session, job_id: int, plan: Plan) -> None:
    """Store a finished plan of ``job_id``: its steps (those not stored yet) and its header."""
    store.insert_ignore(s, STEPS, _step_rows(job_id, plan.steps), ["job_id", "step_order"])
    header = plan.model_dump(mode="json", exclude={"steps"})
    s.merge(m.Plan(job_id=job_id, status=plan.status, header=header))
    s.flush()


def close_job(s: Session, job: m.Job, status: str, error: dict[str, Any] | None = None) -> None:
    """End ``job`` with ``status`` (and ``error``): progress from its steps, ``job_finished``."""
    job.status = status
    job.error = error
    job.finished_at = m.utcnow()
    job.lease_owner = None
    job.lease_expires_at = None
    job.progress = _progress(s, job, [])
    append_events(
        s,
        job.id,
        [{"type": "job_finished", "status": status, "error": error, **job.progress}],
    )


class JobQueue:
    """Claims and lease-fenced writes on the job table."""

    def __init__(self, store: Store, settings: Settings) -> None:
        self.store = store
        self.settings = settings

    @property
    def _lease(self) -> timedelta:
        return timedelta(seconds=self.settings.lease_seconds)

    def _held(self, session: Session, claim: Claim) -> m.Job | None:
        return session.scalars(
            select(m.Job)
            .where(
                m.Job.id == claim.job_id,
                m.Job.status == m.RUNNING,
                m.Job.lease_owner == claim.owner,
            )
            .with_for_update()
        ).first()

    def claim_next(self, owner: str) -> Claim | None:
        """Take the oldest queued job, atomically (``UPDATE … WHERE id = (SELECT …) RETURNING``)."""
        now = m.utcnow()
        oldest = (
            select(m.Job.id)
            .where(m.Job.status == m.QUEUED)
            .order_by(m.Job.id)
            .limit(1)
            .with_for_update(skip_locked=True)
            .scalar_subquery()
        )
        stmt = (
            update(m.Job)
            .where(m.Job.id == oldest, m.Job.status == m.QUEUED)
            .values(
                status=m.RUNNING,
                lease_owner=owner,
                lease_expires_at=now + self._lease,
                heartbeat_at=now,
                attempts=m.Job.attempts + 1,
                started_at=func.coalesce(
                    m.Job.started_at, bindparam("now", now, type_=m.UTCDateTime())
                ),
            )
            .returning(m.Job.id, m.Job.attempts)
        )
        with self.store.write() as s:
            row = s.execute(stmt).first()
            if row is None:
                return None
            job_id, attempt = int(row[0]), int(row[1])
            append_events(s, job_id, [{"type": "job_started", "attempt": attempt, "worker": owner}])
        log.info("job %d claimed by %s (attempt %d)", job_id, owner, attempt)
        return Claim(job_id=job_id, owner=owner, attempt=attempt)

    def job_input(self, claim: Claim) -> JobInput:
        """The stored design, parameters and steps of a claimed job."""
        with self.store.read() as s:
            job = s.get(m.Job, claim.job_id)
            assert job is not None, "a claimed job exists"
            design = s.get(m.Design, job.design_id)
            assert design is not None, "a job's design exists while the job is active"
            data = s.scalar(select(m.DesignFile.data).where(m.DesignFile.design_id == design.id))
            steps = s.scalars(
                select(m.PlanStep.data)
                .where(m.PlanStep.job_id == job.id)
                .order_by(m.PlanStep.order)
            ).all()
            return JobInput(
                job_id=job.id,
                design_id=design.id,
                filename=design.filename,
                data=data or b"",
                options=dict(design.options),
                params=dict(job.params),
                design_name=design.name,
                design_hash=design.content_hash,
                elements=design.elements,
                steps=list(steps),
                run=run_state(s, job.id, steps) if steps else {},
            )

    def record(
        self, claim: Claim, events: Sequence[dict[str, Any]], steps: Sequence[StepModel] = ()
    ) -> Lease:
        """Renew the lease and store events and steps in one transaction (the heartbeat).

        ``steps`` are those solved since the last call and not undone by a ``backtrack`` among
        ``events`` (the supervisor drops those); stored steps a backtrack undid are deleted."""
        now = m.utcnow()
        with self.store.write() as s:
            job = self._held(s, claim)
            if job is None:
                return Lease(held=False)
            job.heartbeat_at = now
            job.lease_expires_at = now + self._lease
            undone = [int(ev["keep"]) for ev in events if ev.get("type") == BACKTRACK]
            if undone:  # the run went back: its steps from there on are undone
                s.execute(
                    delete(STEPS).where(
                        STEPS.c.job_id == claim.job_id, STEPS.c.step_order >= min(undone)
                    )
                )
            self.store.insert_ignore(
                s, STEPS, _step_rows(claim.job_id, steps), ["job_id", "step_order"]
            )
            if events or steps:
                s.flush()
                job.progress = _progress(s, job, events)
                append_events(s, claim.job_id, events)
            return Lease(held=True, cancel=job.cancel_requested)

    def finish(
        self,
        claim: Claim,
        status: str,
        *,
        plan: Plan | None = None,
        error: dict[str, Any] | None = None,
    ) -> bool:
        """Close a job (succeeded, failed, cancelled) with its plan or error; False if not held."""
        with self.store.write() as s:
            job = self._held(s, claim)
            if job is None:
                return False
            if plan is not None:
                store_plan(self.store, s, claim.job_id, plan)
            close_job(s, job, status, error)
        log.info("job %d %s", claim.job_id, status)
        return True

    def _requeue_or_fail(self, s: Session, job: m.Job, reason: str) -> str:
        if job.cancel_requested:
            close_job(s, job, m.CANCELLED)
        elif job.attempts >= self.settings.max_attempts:
            error = {
                "code": "attempts-exhausted",
                "detail": f"the job was started {job.attempts} times; the last time: {reason}",
            }
            close_job(s, job, m.FAILED, error)
        else:
            job.status = m.QUEUED
            job.lease_owner = None
            job.lease_expires_at = None
            append_events(s, job.id, [{"type": "job_requeued", "reason": reason}])
        return job.status

    def release(self, claim: Claim, reason: str, *, count_attempt: bool = True) -> str | None:
        """Give a job back after its child died (or the worker stops): requeue, or fail when out
        of attempts. ``count_attempt=False`` (a clean shutdown) does not use up an attempt."""
        with self.store.write() as s:
            job = self._held(s, claim)
            if job is None:
                return None
            if not count_attempt:
                job.attempts = max(job.attempts - 1, 0)
            status = self._requeue_or_fail(s, job, reason)
        log.warning("job %d released (%s): now %s", claim.job_id, reason, status)
        return status

    def reap(self, gone: Callable[[str], bool] | None = None) -> list[int]:
        """Requeue running jobs whose worker died; returns their ids.

        A worker is dead when its lease expired, or, sooner, when ``gone(owner)`` says its
        process no longer runs and it has missed two heartbeats (a restarted server need not
        wait out the lease of the process it replaces).
        """
        now = m.utcnow()
        quiet = now - timedelta(seconds=2 * self.settings.heartbeat_seconds)
        with self.store.write() as s:
            jobs = s.scalars(
                select(m.Job).where(m.Job.status == m.RUNNING).with_for_update(skip_locked=True)
            ).all()
            requeued = []
            reaped = 0
            for job in jobs:
                owner = job.lease_owner or "?"
                if job.lease_expires_at is not None and job.lease_expires_at < now:
                    reason = f"the lease of {owner} expired (no heartbeat)"
                elif (
                    gone is not None
                    and job.heartbeat_at is not None
                    and job.heartbeat_at < quiet
                    and gone(owner)
                ):
                    reason = f"the worker process of {owner} is gone"
                else:
                    continue
                reaped += 1
                if self._requeue_or_fail(s, job, reason) == m.QUEUED:
                    requeued.append(job.id)
        if reaped:
            log.warning("reaper: %d job(s) of dead workers, requeued %s", reaped, requeued)
        return requeued

    def queued(self) -> int:
        """How many jobs wait."""
        with self.store.read() as s:
            return s.scalar(select(func.count()).where(m.Job.status == m.QUEUED)) or 0
