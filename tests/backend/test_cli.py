"""The service's commands: ``montage submit``, ``montage token``, ``montage serve`` (preload,
refusing the single-user mode off loopback), and the combined parser."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from backend_helpers import (
    REPO,
    LiveServer,
    ServerProcess,
    child_env,
    free_port,
    make_settings,
    wait_for,
    wall_meshes,
    wall_zip,
)
from helpers import obj_bytes

from backend.cli import build_parser
from backend.services.accounts import AccountService
from backend.store import Store
from planner.plan import Plan


def _montage(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "backend.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=REPO,
        env=child_env(),
    )


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    with LiveServer(make_settings(tmp_path_factory.mktemp("cli"), executor="embedded")) as srv:
        yield srv


def _folder(root: Path) -> Path:
    import json

    meshes = wall_meshes(3, 1)
    (root / "meshes").mkdir(parents=True)
    for eid, mesh in meshes.items():
        (root / "meshes" / f"{eid}.obj").write_bytes(obj_bytes(mesh))
    elements = [{"id": eid, "mesh": f"meshes/{eid}.obj"} for eid in meshes]
    (root / "design.json").write_text(
        json.dumps({"format": "montage.design/1", "name": "cli", "elements": elements})
    )
    return root


def test_submit_uploads_a_folder_plans_it_and_downloads_the_plan(
    server: LiveServer, tmp_path: Path
) -> None:
    out = tmp_path / "plan.json"
    r = _montage(
        "submit",
        str(_folder(tmp_path / "design")),
        "--server",
        server.url,
        "--n-max",
        "2",
        "--wait",
        "-o",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    assert "succeeded" in r.stdout and "subgoal_solved" in r.stdout
    plan = Plan.from_json(out.read_bytes())
    assert plan.status == "complete" and [s.order for s in plan.steps] == [0, 1, 2]
    assert plan.parameters["n_max"] == 2


def test_submit_reports_a_rejected_design(server: LiveServer, tmp_path: Path) -> None:
    bad = tmp_path / "bad.zip"
    # Renaming a ZIP entry in place: design.json still names meshes/r0c1.obj, now missing.
    bad.write_bytes(wall_zip(2, 1).replace(b"meshes/r0c1.obj", b"meshes/r0c9.obj"))
    r = _montage("submit", str(bad), "--server", server.url)
    assert r.returncode == 1 and "refused (422)" in r.stderr
    assert "element 'r0c1'" in r.stderr and "elements[1].mesh" in r.stderr


def test_token_mints_a_working_token(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'tokens.sqlite'}"
    r = _montage("token", "alice", "--label", "ci", "--database-url", url)
    assert r.returncode == 0, r.stderr
    token = r.stdout.strip()
    store = Store(url)
    try:
        accounts = AccountService(store)
        assert accounts.authenticate(token) == accounts.ensure("alice")
    finally:
        store.dispose()


def test_serve_refuses_the_single_user_mode_off_loopback() -> None:
    r = _montage("serve", "--host", "0.0.0.0", "--no-preload")
    assert r.returncode == 2 and "--auth token" in r.stderr


def test_serve_preloads_a_design_once(tmp_path: Path) -> None:
    sample = tmp_path / "sample-wall.zip"
    sample.write_bytes(wall_zip(2, 2, name="sample"))
    url = f"sqlite:///{tmp_path / 'montage.sqlite'}"
    proc = ServerProcess(
        tmp_path, free_port(), child_env(), "--database-url", url, "--preload", str(sample)
    )
    try:
        for _ in range(2):  # a restart must not add it again
            proc.start()
            designs = wait_for(lambda: httpx.get(proc.url + "/api/designs").json()["data"])
            assert [d["name"] for d in designs] == ["sample-wall"]
            proc.stop()
    finally:
        proc.stop()


def test_the_parser_has_the_engine_and_the_service_commands() -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert {"validate", "schema", "samples", "serve", "worker", "submit", "token"} <= set(
        sub.choices
    )  # type: ignore[arg-type]
