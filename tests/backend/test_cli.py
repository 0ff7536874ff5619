"""The service's commands: ``montage submit``, ``montage token``, ``montage serve`` (preload,
refusing the single-user mode off loopback), and the combined parser."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from backend_helpers import (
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

from backend.cli import build_parser, main
from backend.services.accounts import AccountService
from backend.store import Store
from planner.plan import Plan


def _montage(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """Run ``montage ARGS`` in this process; (exit code, stdout, stderr)."""
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    with LiveServer(make_settings(tmp_path_factory.mktemp("cli"), executor="embedded")) as srv:
        yield srv


def _folder(root: Path) -> Path:
    meshes = wall_meshes(3, 1)
    (root / "meshes").mkdir(parents=True)
    for eid, mesh in meshes.items():
        (root / "meshes" / f"{eid}.obj").write_bytes(obj_bytes(mesh))
    elements = [{"id": eid, "mesh": f"meshes/{eid}.obj"} for eid in meshes]
    doc = {"format": "montage.design/1", "name": "cli", "elements": elements}
    (root / "design.json").write_text(json.dumps(doc))
    return root


@pytest.mark.slow  # a server process and a real job: 8 s
def test_submit_uploads_a_folder_plans_it_and_downloads_the_plan(
    server: LiveServer, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "plan.json"
    folder = str(_folder(tmp_path / "design"))
    code, stdout, stderr = _montage(
        capsys, "submit", folder, "--server", server.url, "--n-max", "2", "--wait", "-o", str(out)
    )
    assert code == 0, stderr
    assert "succeeded" in stdout and "subgoal_solved" in stdout
    plan = Plan.from_json(out.read_bytes())
    assert plan.status == "complete" and [s.order for s in plan.steps] == [0, 1, 2]
    assert plan.parameters["n_max"] == 2


def test_submit_reports_a_rejected_design(
    server: LiveServer, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.zip"
    # Renaming a ZIP entry in place: design.json still names meshes/r0c1.obj, now missing.
    bad.write_bytes(wall_zip(2, 1).replace(b"meshes/r0c1.obj", b"meshes/r0c9.obj"))
    code, _, stderr = _montage(capsys, "submit", str(bad), "--server", server.url)
    assert code == 1 and "refused (422)" in stderr
    assert "element 'r0c1'" in stderr and "elements[1].mesh" in stderr


def test_token_mints_a_working_token(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    url = f"sqlite:///{tmp_path / 'tokens.sqlite'}"
    code, stdout, stderr = _montage(
        capsys, "token", "alice", "--label", "ci", "--database-url", url
    )
    assert code == 0, stderr
    store = Store(url)
    try:
        accounts = AccountService(store)
        assert accounts.authenticate(stdout.strip()) == accounts.ensure("alice")
    finally:
        store.dispose()


def test_serve_refuses_the_single_user_mode_off_loopback(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, _, stderr = _montage(capsys, "serve", "--host", "0.0.0.0", "--no-preload")
    assert code == 2 and "--auth token" in stderr


@pytest.mark.slow  # two starts of a server process: 5 s
def test_serve_preloads_a_design_once(tmp_path: Path) -> None:
    sample = tmp_path / "sample-wall.zip"
    sample.write_bytes(wall_zip(2, 2, name="sample"))
    url = f"sqlite:///{tmp_path / 'montage.sqlite'}"
    args = ("--database-url", url, "--preload", str(sample), "--executor", "none")
    proc = ServerProcess(tmp_path, free_port(), child_env(), *args)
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
    expected = {"validate", "schema", "samples", "serve", "worker", "submit", "import", "token"}
    assert expected <= set(sub.choices or ())
