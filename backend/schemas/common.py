"""Shapes shared by every resource: problems, pages, ids."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Path, Query
from pydantic import BaseModel, ConfigDict, Field

#: Ids fit a BIGINT and a JavaScript number exactly (2**53 - 1): a larger one is a 422, never
#: an overflow, and the browser's pages never round an id.
MAX_ID = 2**53 - 1

IdPath = Annotated[int, Path(ge=1, le=MAX_ID, description="Resource id.")]
Offset = Annotated[int, Query(ge=0, le=10**9, description="Items to skip.")]
Limit = Annotated[int, Query(ge=1, le=500, description="Items per page.")]


class Problem(BaseModel):
    """An RFC 9457 problem detail; ``code`` is stable, ``detail`` is for people.

    Errors about a design name the ``element`` and the ``field`` they are about.
    """

    model_config = ConfigDict(extra="allow")

    type: str = Field(description="URI of the problem type.")
    title: str
    status: int
    detail: str
    code: str = Field(description="Machine-readable code, e.g. mesh-empty, too-many-jobs.")
    element: str | None = Field(default=None, description="Element the problem is about.")
    field: str | None = Field(default=None, description="Field or file it is about.")
    others: list[str] | None = Field(default=None, description="Further elements involved.")
    errors: list[dict[str, Any]] | None = Field(
        default=None, description="Each failed check of a request that did not validate."
    )


PROBLEM_MEDIA = "application/problem+json"


def problem_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` documenting problem answers with these statuses."""
    words = {
        400: "Malformed request (e.g. broken multipart)",
        401: "Missing or unknown token",
        404: "Not found (or not yours)",
        409: "ConflictError with the resource's state",
        413: "Over a size limit",
        415: "Not a design format",
        422: "Invalid input",
        429: "Too many active jobs",
    }
    return {
        s: {
            "model": Problem,
            "description": words.get(s, "Problem"),
            "content": {PROBLEM_MEDIA: {"schema": {"$ref": "#/components/schemas/Problem"}}},
        }
        for s in statuses
    }
