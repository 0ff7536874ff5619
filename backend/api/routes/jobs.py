"""``/api/jobs``: create, import, list, get, cancel, and the event stream (SSE)."""

from __future__ import annotations

import time
from collections.abc import AsyncIterator
from typing import Annotated, NoReturn

import anyio
from fastapi import APIRouter, Depends, File, Form, Header, Query, Response, UploadFile, status
from fastapi.sse import EventSourceResponse, ServerSentEvent
from starlette.exceptions import HTTPException as StarletteHTTPException

from backend.api.deps import AccountDep, DesignsDep, JobsDep, StateDep
from backend.api.routes.designs import read_upload
from backend.schemas.common import MAX_ID, IdPath, Limit, Offset, problem_responses
from backend.schemas.jobs import JobCreate, JobPublic, JobsPublic, JobStatus
from backend.services.upload_checks import check_json_depth

router = APIRouter(prefix="/jobs", tags=["jobs"])

#: Events sent per database read of a stream.
EVENT_PAGE = 500
#: Milliseconds a browser waits before reconnecting a stream that closed.
RETRY_MS = 1000


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=JobPublic,
    responses=problem_responses(400, 401, 404, 422, 429),
)
def create_job(
    request: JobCreate, account: AccountDep, jobs: JobsDep, response: Response
) -> JobPublic:
    """Queue a planning run of one of your designs with these planner parameters."""
    job = jobs.create(account, request)
    response.headers["Location"] = f"/api/jobs/{job.id}"
    return job


@router.post(
    "/import",
    status_code=status.HTTP_201_CREATED,
    response_model=JobPublic,
    responses=problem_responses(400, 401, 404, 409, 413, 422),
    summary="Import a plan made by `montage plan` as a finished job of one of your designs",
)
def import_job(
    account: AccountDep,
    jobs: JobsDep,
    designs: DesignsDep,
    state: StateDep,
    response: Response,
    design_id: Annotated[int, Form(ge=1, le=MAX_ID, description="The design it was made for.")],
    plan: Annotated[UploadFile, File(description="A montage.plan/1 JSON file.")],
) -> JobPublic:
    """Store a plan made offline as a job of the design, as if the service had planned it: its
    plan, steps, CSV, reports and 3D review are then those of any job. The job's status follows
    the plan's (complete or partial: succeeded); its first event says it was imported.

    Refused, as a problem saying why, unless the plan was made for this design (its content
    hash) and its steps name only the design's elements.
    """
    data = read_upload(plan, state.settings.max_upload_bytes)
    check_json_depth(data, "plan")
    job = jobs.import_plan(account, design_id, data, plan.filename, designs)
    response.headers["Location"] = f"/api/jobs/{job.id}"
    return job


@router.api_route("/import", methods=["GET", "HEAD"], include_in_schema=False, response_model=None)
def import_job_wrong_method() -> NoReturn:
    """405, not the 422 of ``GET /api/jobs/{job_id}`` with the id ``import``."""
    raise StarletteHTTPException(status.HTTP_405_METHOD_NOT_ALLOWED, "Method Not Allowed")


@router.get("", response_model=JobsPublic, responses=problem_responses(401, 422))
def list_jobs(
    account: AccountDep,
    jobs: JobsDep,
    status_: Annotated[JobStatus | None, Query(alias="status")] = None,
    design_id: Annotated[int | None, Query(ge=1, le=MAX_ID)] = None,
    offset: Offset = 0,
    limit: Limit = 50,
) -> JobsPublic:
    """Your jobs, newest first, optionally of one status or design."""
    return jobs.page(account, status=status_, design_id=design_id, offset=offset, limit=limit)


@router.get("/{job_id}", response_model=JobPublic, responses=problem_responses(401, 404, 422))
def get_job(job_id: IdPath, account: AccountDep, jobs: JobsDep) -> JobPublic:
    """A job with its progress."""
    return jobs.get(account, job_id)


@router.post(
    "/{job_id}/cancel",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=JobPublic,
    responses=problem_responses(401, 404, 409, 422),
)
def cancel_job(job_id: IdPath, account: AccountDep, jobs: JobsDep) -> JobPublic:
    """Cancel a job: at once when queued, within seconds when running."""
    return jobs.cancel(account, job_id)


def _owned_job(job_id: IdPath, account: AccountDep, jobs: JobsDep) -> int:
    # Checked before the stream starts, so that a wrong id is a 404 and not an empty stream.
    jobs.get(account, job_id)
    return job_id


@router.get(
    "/{job_id}/events",
    response_class=EventSourceResponse,
    responses=problem_responses(401, 404, 422),
)
async def job_events(
    account: AccountDep,
    jobs: JobsDep,
    state: StateDep,
    job_id: Annotated[int, Depends(_owned_job)],
    # Plain types with defaults: a header cannot be null, so the schema must not say it can.
    last_event_id: Annotated[
        str,
        Header(pattern=r"^\d{1,16}$", description="Resume after this event (set by browsers)."),
    ] = "0",
    after: Annotated[int, Query(ge=0, le=MAX_ID, description="Resume after this event id.")] = 0,
) -> AsyncIterator[ServerSentEvent]:
    """The job's events as server-sent events, from the first (or after ``Last-Event-ID``).

    Each event's ``id`` is its number in the job, ``event`` its type, ``data`` its JSON. The
    stream ends after ``job_finished``; it also closes after ``sse_max_seconds`` so that proxies
    see it end, and the client reconnects with ``Last-Event-ID``.
    """
    settings = state.settings
    last = max(after, int(last_event_id))
    deadline = time.monotonic() + settings.sse_max_seconds
    first = True
    while True:
        events, over = await anyio.to_thread.run_sync(
            jobs.events_after, account, job_id, last, EVENT_PAGE
        )
        for ev in events:
            yield ServerSentEvent(
                raw_data=ev.data, event=ev.type, id=str(ev.seq), retry=RETRY_MS if first else None
            )
            first = False
            last = ev.seq
        if over:
            return
        if not events:
            if time.monotonic() > deadline:
                return
            await anyio.sleep(settings.sse_poll_seconds)
