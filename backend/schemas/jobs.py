"""Jobs over the API: planner parameters, the job, its progress."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from backend.schemas.common import MAX_ID
from planner.outcome import Outcome
from planner.run import JsonInt, PlannerParams

__all__ = ["JobCreate", "JobProgress", "JobPublic", "JobsPublic", "PlannerParams"]


JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]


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
    status: JobStatus = Field(
        description="The job's own state; a succeeded job may hold a partial plan: read outcome."
    )
    outcome: Outcome | None = Field(
        default=None,
        description="What the finished run achieved (planner.outcome): complete, complete "
        "with temporary supports, partial (n of N placed), failed or cancelled; null while "
        "the job is queued or running.",
    )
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
