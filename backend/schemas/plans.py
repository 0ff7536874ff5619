"""Plans over the API: the document is ``montage.plan/1`` itself; steps come in pages."""

from __future__ import annotations

from pydantic import BaseModel, Field

from planner.plan import Plan as Plan
from planner.plan import PlanStep as PlanStep


class StepsPublic(BaseModel):
    """A page of a plan's steps, in construction order."""

    data: list[PlanStep]
    count: int = Field(description="Steps stored so far.")
