"""The review's way to the data: the service's own REST API, called like the browser calls it.

The frontend does not import the backend (``backend → frontend → planner``): the 3D review reads
jobs, designs, plan steps and the event stream over ``/api`` on loopback, with the reviewer's
credentials, so ownership and authentication are the API's, not a second copy of them.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator
from typing import Any

import httpx

from frontend._sse import iter_sse
from planner.plan import PlanStep

log = logging.getLogger(__name__)

#: Steps read per request (each carries its trajectories).
STEP_PAGE = 200


class ApiProblemError(Exception):
    """The API refused a request; ``status`` and the problem document's ``detail``/``code``."""

    def __init__(self, status: int, detail: str, code: str | None = None) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail
        self.code = code


class MontageApi:
    """A small synchronous client of ``/api`` (one per review session; not thread-safe)."""

    def __init__(self, base_url: str, token: str | None = None, timeout: float = 30.0) -> None:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.base_url = base_url.rstrip("/")
        self._headers = headers
        self._client = httpx.Client(base_url=self.base_url, headers=headers, timeout=timeout)

    def close(self) -> None:
        """Close the connection pool."""
        self._client.close()

    def _get(self, path: str, **params: Any) -> httpx.Response:
        r = self._client.get(path, params=params or None)
        if r.status_code >= 400:
            raise _problem(r)
        return r

    def job(self, job_id: int) -> dict[str, Any]:
        """``GET /api/jobs/{id}``."""
        doc: dict[str, Any] = self._get(f"/api/jobs/{job_id}").json()
        return doc

    def jobs(self, design_id: int) -> list[dict[str, Any]]:
        """The latest jobs of a design (newest first)."""
        doc = self._get("/api/jobs", design_id=design_id, limit=50).json()
        return list(doc.get("data", []))

    def design(self, design_id: int) -> dict[str, Any]:
        """``GET /api/designs/{id}``."""
        doc: dict[str, Any] = self._get(f"/api/designs/{design_id}").json()
        return doc

    def design_file(self, design_id: int) -> bytes:
        """The design as uploaded."""
        return self._get(f"/api/designs/{design_id}/file").content

    def plan_header(self, job_id: int) -> dict[str, Any]:
        """The plan document without its steps (summary, status, robots)."""
        doc: dict[str, Any] = self._get(f"/api/jobs/{job_id}/plan").json()
        doc.pop("steps", None)
        return doc

    def steps(self, job_id: int, offset: int = 0) -> list[PlanStep]:
        """Every stored step from ``offset`` on, with trajectories."""
        out: list[PlanStep] = []
        while True:
            page = self._get(
                f"/api/jobs/{job_id}/plan/steps", offset=offset + len(out), limit=STEP_PAGE
            ).json()
            data = [PlanStep.model_validate(s) for s in page.get("data", [])]
            out += data
            if len(data) < STEP_PAGE or offset + len(out) >= int(page.get("count", 0)):
                return out

    def events(
        self, job_id: int, after: int = 0, timeout: float = 60.0
    ) -> Iterator[tuple[int, str, dict[str, Any]]]:
        """The job's events after ``after`` as (seq, type, data), until the stream closes."""
        with self._client.stream(
            "GET",
            f"/api/jobs/{job_id}/events",
            params={"after": after},
            timeout=httpx.Timeout(timeout, read=timeout),
        ) as r:
            if r.status_code >= 400:
                r.read()
                raise _problem(r)
            for seq, event, data in iter_sse(r.iter_lines()):
                try:
                    doc = json.loads(data)
                except json.JSONDecodeError:
                    log.warning("job %d: event %d is not JSON", job_id, seq)
                    continue
                yield seq, event, doc if isinstance(doc, dict) else {}


def _problem(r: httpx.Response) -> ApiProblemError:
    try:
        doc = r.json()
    except ValueError:
        doc = {}
    detail = str(doc.get("detail") or r.reason_phrase or f"HTTP {r.status_code}")
    return ApiProblemError(r.status_code, detail, doc.get("code"))
