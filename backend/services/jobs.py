"""Jobs for the API: create (with the per-account limit), import a plan made elsewhere, list,
get, cancel, read events."""

from __future__ import annotations

import json
import logging
from collections import Counter
from collections.abc import Callable, Collection
from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError
from sqlalchemy import func, select
from sqlalchemy.orm import object_session

from backend.errors import ConflictError, InvalidInputError, TooManyJobsError
from backend.schemas.jobs import JobCreate, JobProgress, JobPublic, JobsPublic, PlannerParams
from backend.services import owned
from backend.services.designs import DesignService, clean_filename
from backend.services.events import append_events
from backend.services.queue import close_job, plan_outcome, store_plan
from backend.settings import Settings
from backend.store import Store
from backend.store import models as m
from planner.outcome import Outcome, job_outcome
from planner.plan import PLAN_FORMAT, Plan

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StoredEvent:
    """One stored event: its per-job number, type and JSON text."""

    seq: int
    type: str
    data: str


def outcome(row: m.Job) -> Outcome | None:
    """The outcome of a finished job (:mod:`planner.outcome`): from its stored plan, else
    from its state and the steps it stored; None while it is queued or running."""
    if row.status not in m.FINAL:
        return None
    progress = row.progress or {}
    placed, total = int(progress.get("placed", 0)), int(progress.get("total", 0))
    session = object_session(row)
    stored = session.get(m.Plan, row.id) if session is not None else None
    if stored is None:
        return job_outcome(row.status, None, placed, total)
    summary = stored.header.get("summary", {})
    return job_outcome(
        row.status,
        stored.status,
        int(summary.get("parts_placed", placed)),
        int(summary.get("parts_total", total)),
        len(summary.get("needs_support", ())),
    )


def public(row: m.Job) -> JobPublic:
    """The API's view of a job row."""
    return JobPublic(
        id=row.id,
        design_id=row.design_id,
        status=row.status,  # type: ignore[arg-type]
        outcome=outcome(row),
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


#: Validation errors of a plan file quoted in its problem.
QUOTED_ERRORS = 5


def _where(loc: tuple[int | str, ...]) -> str:
    return ".".join(map(str, loc)) or "the document"


def read_plan(data: bytes) -> Plan:
    """``data`` as a ``montage.plan/1`` plan, or a problem saying what is wrong with it."""
    try:
        plan = Plan.from_json(data)
    except ValidationError as exc:
        errors = exc.errors(include_url=False, include_input=False, include_context=False)
        if errors and errors[0]["type"] == "json_invalid":
            raise InvalidInputError(
                f"the plan file is not JSON: {errors[0]['msg']}", code="plan-invalid", field="plan"
            ) from exc
        where = "; ".join(f"{_where(e['loc'])}: {e['msg']}" for e in errors[:QUOTED_ERRORS])
        raise InvalidInputError(
            f"the plan file is not a {PLAN_FORMAT} plan ({len(errors)} error(s)): {where}",
            code="plan-invalid",
            field="plan",
            errors=[
                {"loc": list(e["loc"]), "msg": e["msg"], "type": e["type"]}
                for e in errors[:QUOTED_ERRORS]
            ],
        ) from exc
    try:
        json.dumps(plan.model_dump(mode="json"), allow_nan=False)
    except ValueError as exc:
        raise InvalidInputError(
            "the plan holds a number that is not finite (NaN or infinity)",
            code="plan-invalid",
            field="plan",
        ) from exc
    return plan


def _check_steps(plan: Plan, elements: Collection[str], design: str) -> None:
    """Refuse steps naming elements ``design`` lacks, or two steps of one order or element."""
    known = set(elements)
    for i, st in enumerate(plan.steps):
        named = [st.element, *(a.element for a in st.actions), *st.support_parts]
        unknown = [e for e in named if e not in known]
        if unknown:
            raise InvalidInputError(
                f"step {st.order} of the plan names element {unknown[0]!r}, which design "
                f"{design} does not have",
                code="plan-element-unknown",
                element=unknown[0],
                field=f"steps[{i}]",
            )
    for what, counts in (
        ("order", Counter(str(st.order) for st in plan.steps)),
        ("element", Counter(repr(st.element) for st in plan.steps)),
    ):
        twice = [k for k, n in counts.items() if n > 1]
        if twice:
            raise InvalidInputError(
                f"more than one step of the plan has {what} {twice[0]}",
                code="plan-steps-repeated",
                field="steps",
            )


def _params(plan: Plan) -> PlannerParams:
    """The planner parameters of a plan (keys that are no planner parameter are left out)."""
    given = {k: v for k, v in plan.parameters.items() if k in PlannerParams.model_fields}
    try:
        return PlannerParams.model_validate(given)
    except ValidationError as exc:
        where = "; ".join(f"{_where(e['loc'])}: {e['msg']}" for e in exc.errors()[:QUOTED_ERRORS])
        raise InvalidInputError(
            f"the plan's parameters are not the planner's: {where}",
            code="plan-invalid",
            field="parameters",
        ) from exc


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

    def import_plan(
        self,
        account_id: int,
        design_id: int,
        data: bytes,
        filename: str | None,
        designs: DesignService,
    ) -> JobPublic:
        """A finished job of one of the account's designs holding the plan file ``data``
        (``montage.plan/1``, made by ``montage plan`` elsewhere), stored as a run's plan is.

        Refused unless the plan was made for this very design (its content hash) and its steps
        name only the design's elements; its status gives the job's as a run's would.
        """
        design = designs.get(account_id, design_id)
        plan = read_plan(data)
        label = f"{design.name!r} (id {design.id}, hash {design.content_hash[:12]}…)"
        if plan.design_hash != design.content_hash:
            raise InvalidInputError(
                f"the plan was made for design {plan.design_name!r} "
                f"(hash {plan.design_hash[:12] or 'none'}…), not for {label}",
                code="plan-design-mismatch",
                field="design_hash",
            )
        _check_steps(plan, designs.element_ids(account_id, design_id), label)
        params = _params(plan)
        status, error = plan_outcome(plan)
        imported: dict[str, Any] = {
            "type": "job_imported",
            "detail": "imported from a file",
            "filename": clean_filename(filename),
            "plan_status": plan.status,
            "parts_placed": plan.summary.parts_placed,
            "parts_total": plan.summary.parts_total,
        }
        with self.store.write() as s:
            row = owned(s, m.Design, design_id, account_id)
            if row.content_hash != plan.design_hash:  # replaced meanwhile (never, today)
                raise ConflictError(f"design {design_id} changed", code="design-changed")
            job = m.Job(
                account_id=account_id,
                design_id=design_id,
                params=params.model_dump(mode="json"),
                status=status,
                progress={"placed": 0, "total": row.elements, "fraction": 0.0},
            )
            s.add(job)
            s.flush()
            append_events(s, job.id, [imported])
            store_plan(self.store, s, job.id, plan)
            close_job(s, job, status, error)
            s.flush()
            s.refresh(job)
            result = public(job)
        log.info(
            "job %d imported for design %d: %s plan, %d steps",
            result.id,
            design_id,
            plan.status,
            len(plan.steps),
        )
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
