"""``/api/health`` and the published JSON Schemas of the formats."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter
from pydantic import BaseModel

from backend.api.deps import StateDep

router = APIRouter(tags=["meta"])


class Health(BaseModel):
    """The service is up; how it runs jobs and checks callers."""

    status: Literal["ok"] = "ok"
    version: str
    executor: str
    auth: str


@router.get("/health", response_model=Health)
def health(state: StateDep) -> Health:
    """Liveness and configuration."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        v = version("montage")
    except PackageNotFoundError:
        v = "unknown"
    return Health(version=v, executor=state.settings.executor, auth=state.settings.auth)


@router.get("/schemas/design", response_model=dict[str, Any])
def design_schema() -> dict[str, Any]:
    """The JSON Schema of ``design.json`` (``montage.design/1``)."""
    from planner.formats.schema import design_json_schema

    return design_json_schema()


@router.get("/schemas/plan", response_model=dict[str, Any])
def plan_schema() -> dict[str, Any]:
    """The JSON Schema of ``montage.plan/1``."""
    from planner.plan import plan_json_schema

    return plan_json_schema()
