"""The app leaves ``/`` to the frontend: a ``frontend.web.router`` is included after the API."""

from __future__ import annotations

import importlib.machinery
import sys
import types
from pathlib import Path

import pytest
from backend_helpers import LiveServer, make_settings, upload, wait_job, wall_zip
from fastapi import APIRouter
from fastapi.responses import HTMLResponse


def test_the_frontend_router_mounts_at_the_root(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    router = APIRouter()

    @router.get("/", response_class=HTMLResponse)
    def index() -> str:
        return "<h1>Montage</h1>"

    @router.get("/api/health")
    def shadow() -> dict[str, str]:  # must never win over the API
        return {"status": "frontend"}

    web = types.ModuleType("frontend.web")
    web.__spec__ = importlib.machinery.ModuleSpec("frontend.web", None)
    web.router = router  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "frontend.web", web)
    with LiveServer(make_settings(tmp_path, executor="none")) as srv, srv.client() as c:
        assert c.get("/").text == "<h1>Montage</h1>"
        assert c.get("/api/health").json()["status"] == "ok"


def test_a_missing_engine_fails_the_job_with_a_clear_problem(tmp_path: Path) -> None:
    settings = make_settings(tmp_path, executor="embedded", engine="planner.no_such_engine:plan")
    with LiveServer(settings) as srv, srv.client() as c:
        design = upload(c, wall_zip(2, 1)).json()
        job = c.post("/api/jobs", json={"design_id": design["id"]}).json()
        done = wait_job(c, job["id"])
        assert done["status"] == "failed" and done["attempts"] == 1
        assert done["error"]["code"] == "engine-missing"
        assert "planner.no_such_engine:plan" in done["error"]["detail"]
