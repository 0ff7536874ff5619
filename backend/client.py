"""A small client of the API (``montage submit`` uses it; so can scripts).

>>> c = MontageClient("http://127.0.0.1:8000")
>>> design = c.upload(Path("samples/wall-40.zip"))
>>> job = c.create_job(design["id"], {"stability": "statics"})
>>> final = c.follow(job["id"], on_event=print)
>>> Path("plan.json").write_bytes(c.plan(job["id"]))
>>> c.import_plan(design["id"], Path("offline-plan.json"))  # a plan from `montage plan`
"""

from __future__ import annotations

import io
import json
import logging
import time
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx

from frontend._sse import iter_sse
from planner.formats.params import DesignParams

log = logging.getLogger(__name__)

#: Seconds to wait before reconnecting a dropped event stream.
RECONNECT_SECONDS = 1.0


class ApiError(Exception):
    """The server answered with a problem document."""

    def __init__(self, status: int, problem: dict[str, Any]) -> None:
        super().__init__(problem.get("detail") or f"HTTP {status}")
        self.status = status
        self.problem = problem


def bundle_bytes(path: Path) -> tuple[str, bytes]:
    """A design file as (name, bytes); a folder is zipped (its files relative to it)."""
    if not path.is_dir():
        return path.name, path.read_bytes()
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for p in sorted(path.rglob("*")):
            if p.is_file():
                zf.write(p, p.relative_to(path).as_posix())
    return path.name + ".zip", buf.getvalue()


class MontageClient:
    """The REST API over httpx; ``token`` is needed when the server runs with ``--auth token``."""

    def __init__(self, server: str, token: str | None = None, timeout: float = 120.0) -> None:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.http = httpx.Client(base_url=server.rstrip("/"), headers=headers, timeout=timeout)

    def close(self) -> None:
        """Close the connection pool."""
        self.http.close()

    def _json(self, response: httpx.Response) -> Any:
        if response.status_code >= 400:
            try:
                problem = response.json()
            except ValueError:
                problem = {"detail": response.text[:500]}
            raise ApiError(response.status_code, problem)
        return response.json()

    def upload(
        self,
        path: Path,
        *,
        supports: list[str] | None = None,
        overlaps: str = "file",
        up_axis: str = "auto",
        name: str | None = None,
        params: DesignParams | None = None,
    ) -> dict[str, Any]:
        """Upload a design file or folder; returns the stored design. ``params`` are the design
        parameters (friction, material, ...); ``supports``, ``overlaps`` and ``up_axis`` add to
        them."""
        filename, data = bundle_bytes(path)
        base = params or DesignParams()
        given = base.model_copy(
            update={
                "supports": [*base.supports, *(supports or [])],
                "overlaps": overlaps if overlaps != "file" else base.overlaps,
                "up_axis": up_axis if up_axis != "auto" else base.up_axis,
            }
        )
        form = {k: str(v) for k, v in given.load_options().items() if k != "supports"}
        if given.supports:
            form["supports"] = ",".join(given.supports)
        if name:
            form["name"] = name
        r = self.http.post("/api/designs", files={"file": (filename, data)}, data=form)
        result: dict[str, Any] = self._json(r)
        return result

    def set_options(self, design_id: int, params: DesignParams) -> dict[str, Any]:
        """Re-check a stored design with other design parameters."""
        body = params.model_dump(mode="json", exclude_none=True)
        r = self.http.put(f"/api/designs/{design_id}/options", json=body)
        result: dict[str, Any] = self._json(r)
        return result

    def create_job(self, design_id: int, params: dict[str, Any] | None = None) -> dict[str, Any]:
        """Queue a planning job."""
        r = self.http.post("/api/jobs", json={"design_id": design_id, "params": params or {}})
        result: dict[str, Any] = self._json(r)
        return result

    def import_plan(self, design_id: int, path: Path) -> dict[str, Any]:
        """Store a ``montage.plan/1`` file made offline as a finished job of the design."""
        files = {"plan": (path.name, path.read_bytes(), "application/json")}
        r = self.http.post("/api/jobs/import", files=files, data={"design_id": str(design_id)})
        result: dict[str, Any] = self._json(r)
        return result

    def job(self, job_id: int) -> dict[str, Any]:
        """A job's state."""
        result: dict[str, Any] = self._json(self.http.get(f"/api/jobs/{job_id}"))
        return result

    def cancel(self, job_id: int) -> dict[str, Any]:
        """Cancel a job."""
        result: dict[str, Any] = self._json(self.http.post(f"/api/jobs/{job_id}/cancel"))
        return result

    def events(self, job_id: int, after: int = 0) -> Iterator[tuple[int, str, dict[str, Any]]]:
        """The job's events (seq, type, data) until ``job_finished``, reconnecting as needed."""
        last = after
        while True:
            try:
                headers = {"Last-Event-ID": str(last)} if last else {}
                with self.http.stream(
                    "GET", f"/api/jobs/{job_id}/events", headers=headers, timeout=None
                ) as r:
                    if r.status_code >= 400:
                        r.read()
                        self._json(r)
                    for ident, event, data in iter_sse(r.iter_lines()):
                        last = ident or last
                        yield last, event, json.loads(data)
                        if event == "job_finished":
                            return
            except httpx.TransportError as exc:
                log.info("event stream dropped (%s); reconnecting after %d", exc, last)
            time.sleep(RECONNECT_SECONDS)

    def follow(
        self, job_id: int, on_event: Callable[[int, str, dict[str, Any]], None] | None = None
    ) -> dict[str, Any]:
        """Follow the job's events to the end; returns the finished job."""
        for seq, event, data in self.events(job_id):
            if on_event is not None:
                on_event(seq, event, data)
        return self.job(job_id)

    def plan(self, job_id: int) -> bytes:
        """The plan document (``montage.plan/1``) as bytes."""
        r = self.http.get(f"/api/jobs/{job_id}/plan")
        if r.status_code >= 400:
            self._json(r)
        return r.content
