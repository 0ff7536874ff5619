"""Jobs for the API: create (with the per-account limit), list, get, cancel, read events."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

from sqlalchemy import func, select

from backend.errors import ConflictError, TooManyJobsError
from backend.schemas.jobs import JobCreate, JobProgress, JobPublic, JobsPublic, PlannerParams
from backend.services import owned
from backend.services.events import append_events
from backend.settings import Settings
from backend.store import Store
from backend.store import models as m

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StoredEvent:
    """One stored event: its per-job number, type and JSON text."""

    seq: int
    type: str
    data: str


def public(row: m.Job) -> JobPublic:
    """The API's view of a job row."""
    return JobPublic(
        id=row.id,
        design_id=row.design_id,
        status=row.status,  # type: ignore[arg-type]
        params=PlannerParams.model_validate(row.params),
        progress=JobProgress.model_validate(row.progress or {}),
        attempts=row.attempts,
        cancel_requested=row.cancel_requested,
        error=row.error,
        events=row.last_event_seq,
        created_at=row.created_at,
        started_at=row.started_at,
        finished_at=row.finished_at,
    )


class JobService:
    """An account's jobs. ``notify`` is called after a job is queued (wakes the workers)."""

    def __init__(self, store: Store, settings: Settings, notify: Callable[[], None]) -> None:
        self.store = store
        self.settings = settings
        self.notify = notify

    def create(self, account_id: int, request: JobCreate) -> JobPublic:
        """Queue a planning job of one of the account's designs."""
        with self.store.write() as s:
            design = owned(s, m.Design, request.design_id, account_id)
            # Lock the account row so that two requests cannot both pass the limit (PostgreSQL;
            # SQLite's BEGIN IMMEDIATE already serialises them).
            s.execute(select(m.Account.id).where(m.Account.id == account_id).with_for_update())
            active = s.scalar(
                select(func.count()).where(
                    m.Job.account_id == account_id, m.Job.status.in_(m.ACTIVE)
                )
            )
            limit = self.settings.max_active_jobs
            if (active or 0) >= limit:
                raise TooManyJobsError(
                    f"the account has {active} queued or running jobs; the limit is {limit}",
                    limit=limit,
                )
            job = m.Job(
                account_id=account_id,
                design_id=design.id,
                params=request.params.model_dump(mode="json"),
                status=m.QUEUED,
                progress={"placed": 0, "total": design.elements, "fraction": 0.0},
            )
            s.add(job)
            s.flush()
            append_events(s, job.id, [{"type": "job_queued", "design_id": design.id}])
            s.flush()
            s.refresh(job)
            result = public(job)
        log.info("job %d queued for design %d", result.id, result.design_id)
        self.notify()
        return result

    def page(
        self,
        account_id: int,
        *,
        status: str | None = None,
        design_id: int | None = None,
        offset: int = 0,
        limit: int = 50,
    ) -> JobsPublic:
        """A page of the account's jobs, newest first."""
        where = [m.Job.account_id == account_id]
        if status is not None:
            where.append(m.Job.status == status)
        if design_id is not None:
            where.append(m.Job.design_id == design_id)
        with self.store.read() as s:
            count = s.scalar(select(func.count()).where(*where)) or 0
            rows = s.scalars(
                select(m.Job).where(*where).order_by(m.Job.id.desc()).offset(offset).limit(limit)
            ).all()
            return JobsPublic(data=[public(r) for r in rows], count=count)

    def get(self, account_id: int, job_id: int) -> JobPublic:
        """One job."""
        with self.store.read() as s:
            return public(owned(s, m.Job, job_id, account_id))

    def cancel(self, account_id: int, job_id: int) -> JobPublic:
        """Cancel: a queued job ends at once, a running one when its supervisor stops the child."""
        with self.store.write() as s:
            job = owned(s, m.Job, job_id, account_id)
            if job.status == m.QUEUED:
                job.status = m.CANCELLED
                job.finished_at = m.utcnow()
                job.cancel_requested = True
                s.flush()
                append_events(
                    s, job.id, [{"type": "job_finished", "status": m.CANCELLED, "error": None}]
                )
            elif job.status == m.RUNNING:
                if not job.cancel_requested:
                    job.cancel_requested = True
                    s.flush()
                    append_events(s, job.id, [{"type": "job_cancel_requested"}])
            elif job.status != m.CANCELLED:
                raise ConflictError(f"job {job_id} has already {job.status}", code="job-finished")
            s.flush()
            s.refresh(job)
            return public(job)

    def events_after(
        self, account_id: int, job_id: int, after: int, limit: int = 500
    ) -> tuple[list[StoredEvent], bool]:
        """Events with ``seq > after``, and whether the stream is over (job final, all sent)."""
        with self.store.read() as s:
            job = owned(s, m.Job, job_id, account_id)
            rows = s.execute(
                select(m.JobEvent.seq, m.JobEvent.type, m.JobEvent.data)
                .where(m.JobEvent.job_id == job_id, m.JobEvent.seq > after)
                .order_by(m.JobEvent.seq)
                .limit(limit)
            ).all()
            events = [StoredEvent(int(r[0]), str(r[1]), str(r[2])) for r in rows]
            last = events[-1].seq if events else after
            return events, job.status in m.FINAL and last >= job.last_event_seq
