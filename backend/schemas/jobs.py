"""Jobs over the API: planner parameters, the job, its progress."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from backend.schemas.common import MAX_ID


def _number_not_text(value: Any) -> Any:
    if isinstance(value, bool | str):
        raise ValueError("must be a JSON number")
    return value


JsonInt = Annotated[int, BeforeValidator(_number_not_text)]
JsonFloat = Annotated[float, BeforeValidator(_number_not_text)]

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]


class PlannerParams(BaseModel):
    """Parameters of a planning run (``montage plan`` options), passed to the engine as a dict.

    Numbers must be JSON numbers: ``"n_max": "2"`` or ``true`` is refused, not coerced, as the
    schema says (``2.0`` is an integer in JSON Schema and is accepted).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    stability: Literal["neighbors", "statics"] = Field(
        default="neighbors", description="ψ: ψ_neighbors or ψ_statics (paper §IV-C)."
    )
    n_max: JsonInt = Field(default=1, ge=1, le=5, description="Largest horizon n_h (paper §V-D.2).")
    seed: JsonInt = Field(default=0, ge=0, le=2**31 - 1, description="Seed of every random choice.")
    scale: JsonFloat = Field(
        default=1.0, ge=0.1, le=1.0, description="Scale elements (the paper planned at 0.8)."
    )
    time_limit_s: (
        Annotated[float, Field(ge=1, le=7 * 24 * 3600), BeforeValidator(_number_not_text)] | None
    ) = Field(default=None, description="Deadline of the whole run, seconds.")


class JobCreate(BaseModel):
    """A request to plan a design."""

    model_config = ConfigDict(extra="forbid")

    design_id: JsonInt = Field(ge=1, le=MAX_ID)
    params: PlannerParams = Field(default_factory=PlannerParams)


class JobProgress(BaseModel):
    """Where the run is, from its events."""

    placed: int = Field(default=0, description="Steps stored.")
    total: int = Field(default=0, description="Elements of the design.")
    fraction: float = Field(default=0.0, ge=0, le=1)
    subgoal: int | None = Field(default=None, description="Current subgoal index.")
    n_h: int | None = Field(default=None, description="Current horizon.")
    last_event: str | None = Field(default=None, description="Type of the last event.")


class JobPublic(BaseModel):
    """A job."""

    id: int
    design_id: int
    status: JobStatus
    params: PlannerParams
    progress: JobProgress
    attempts: int = Field(description="Times a worker started it (crashes and requeues add one).")
    cancel_requested: bool
    error: dict[str, Any] | None = Field(description="Problem detail of a failed job.")
    events: int = Field(description="Events stored; the SSE ids run 1..events.")
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None


class JobsPublic(BaseModel):
    """A page of jobs, newest first."""

    data: list[JobPublic]
    count: int
