"""``/api/jobs/{id}/plan``: the plan document, its steps in pages, the sequence as CSV."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query
from fastapi.responses import JSONResponse, StreamingResponse

from backend.api.deps import AccountDep, PlansDep
from backend.schemas.common import IdPath, Limit, Offset, problem_responses
from backend.schemas.plans import Plan, StepsPublic

router = APIRouter(prefix="/jobs/{job_id}/plan", tags=["plans"])


class PlanJSON(JSONResponse):
    """The plan's JSON text as assembled by the service (not serialised again)."""

    def render(self, content: Any) -> bytes:
        """Text goes out as it is; anything else as JSON."""
        return content.encode() if isinstance(content, str) else super().render(content)


@router.get(
    "",
    response_class=PlanJSON,
    responses={
        200: {"model": Plan, "description": "The plan; partial while the job runs."},
        **problem_responses(401, 404, 422),
    },
)
def get_plan(job_id: IdPath, account: AccountDep, plans: PlansDep) -> PlanJSON:
    """The ``montage.plan/1`` document of a job: the full plan once it succeeded, else the
    steps solved so far with ``status`` partial, failed or cancelled."""
    return PlanJSON(plans.document(account, job_id))


@router.get("/steps", response_model=StepsPublic, responses=problem_responses(401, 404, 422))
def get_steps(
    job_id: IdPath,
    account: AccountDep,
    plans: PlansDep,
    offset: Offset = 0,
    limit: Limit = 50,
    trajectories: Annotated[bool, Query(description="Include the sampled motions.")] = True,
) -> StepsPublic:
    """A page of the plan's steps in construction order."""
    return plans.steps(account, job_id, offset=offset, limit=limit, trajectories=trajectories)


@router.get(
    "/sequence.csv",
    response_class=StreamingResponse,
    responses={
        200: {"content": {"text/csv": {}}, "description": "One row per step."},
        **problem_responses(401, 404, 422),
    },
)
def get_sequence_csv(job_id: IdPath, account: AccountDep, plans: PlansDep) -> StreamingResponse:
    """The construction sequence: order, element, agents, duration, ψ, bound timings."""
    rows = plans.sequence_csv(account, job_id)
    return StreamingResponse(
        rows,
        media_type="text/csv; charset=utf-8",
        headers={"Content-Disposition": f'attachment; filename="plan-{job_id}-sequence.csv"'},
    )
