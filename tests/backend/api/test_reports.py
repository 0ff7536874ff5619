"""``/api/jobs/{id}/report.html``, ``/report.pdf`` and ``/plan.gltf`` on a real uvicorn, for a
job the real engine planned (four blocks, switching configurations only)."""

from __future__ import annotations

import csv
import io
import json
import shutil
import subprocess
import zipfile
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pygltflib
import pytest
from backend_helpers import LiveServer, make_settings, upload, wait_job
from helpers import box, obj_bytes

from planner.export import CSV_COLUMNS, sequence_csv
from planner.plan import Plan

#: Three stacked blocks and one beside them: the real engine plans them in seconds.
TOWER = {
    "a": (0.0, 0.15),
    "b": (0.0, 0.45),
    "c": (0.0, 0.75),
    "d": (1.5, 0.15),
}


def _tower_zip() -> bytes:
    doc = {
        "name": "tower",
        "material": "stone",
        "site": {"ground_z": 0},
        "elements": [{"id": k, "mesh": f"meshes/{k}.obj"} for k in TOWER],
    }
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("design.json", json.dumps(doc))
        for k, (x, z) in TOWER.items():
            zf.writestr(f"meshes/{k}.obj", obj_bytes(box((0.6, 0.4, 0.3), (x, 0.0, z))))
    return buf.getvalue()


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """The service with token auth, embedded workers and the real engine."""
    settings = make_settings(
        tmp_path_factory.mktemp("reports"),
        auth="token",
        executor="embedded",
        engine="planner.run:plan_design",
        lease_seconds=30.0,
    )
    with LiveServer(settings) as srv:
        yield srv


@pytest.fixture(scope="module")
def client(server: LiveServer) -> Iterator[httpx.Client]:
    """A client of the account that owns the job."""
    with server.client(server.state.accounts.create_token("architect"), timeout=120) as c:
        yield c


@pytest.fixture(scope="module")
def job(client: httpx.Client) -> dict[str, Any]:
    """The tower, uploaded and planned to the end."""
    r = upload(client, _tower_zip(), "tower.zip")
    assert r.status_code == 201, r.text
    params = {"paths": False, "t_subgoal": 30}
    r = client.post("/api/jobs", json={"design_id": r.json()["id"], "params": params})
    assert r.status_code == 201, r.text
    done = wait_job(client, r.json()["id"], timeout=300)
    assert done["status"] == "succeeded", done
    return done


@pytest.fixture(scope="module")
def plan(client: httpx.Client, job: dict[str, Any]) -> Plan:
    """The job's plan as the API gives it."""
    return Plan.from_json(client.get(f"/api/jobs/{job['id']}/plan").content)


def test_report_html(client: httpx.Client, job: dict[str, Any], plan: Plan) -> None:
    r = client.get(f"/api/jobs/{job['id']}/report.html")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("text/html")
    assert "Construction plan: tower" in r.text
    for step in plan.steps:
        assert f'<td class="part">{step.element}</td>' in r.text


@pytest.mark.skipif(not shutil.which("pdftotext"), reason="poppler-utils is not installed")
def test_report_pdf(client: httpx.Client, job: dict[str, Any], tmp_path: Path) -> None:
    r = client.get(f"/api/jobs/{job['id']}/report.pdf")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "application/pdf"
    assert "attachment" in r.headers["content-disposition"]
    assert r.content.startswith(b"%PDF-")
    (tmp_path / "r.pdf").write_bytes(r.content)
    text = subprocess.run(
        ["pdftotext", str(tmp_path / "r.pdf"), "-"], capture_output=True, text=True, check=True
    ).stdout
    assert "Construction plan: tower" in text and "4 of 4" in text


def test_plan_gltf(client: httpx.Client, job: dict[str, Any], plan: Plan, tmp_path: Path) -> None:
    r = client.get(f"/api/jobs/{job['id']}/plan.gltf")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("model/gltf+json")
    (tmp_path / "p.gltf").write_bytes(r.content)
    doc = pygltflib.GLTF2().load(str(tmp_path / "p.gltf"))
    (anim,) = doc.animations
    names = [n.name for n in doc.nodes]
    moved = Counter(names[c.target.node] for c in anim.channels if c.target.path == "translation")
    assert {f"element {s.element}" for s in plan.steps} <= set(moved)
    assert set(moved.values()) == {1}
    end = max(doc.accessors[s.input].max[0] for s in anim.samplers)
    assert end == pytest.approx(sum(s.duration for s in plan.steps), abs=1e-3)


def test_the_sequence_csv_is_the_exporters(
    client: httpx.Client, job: dict[str, Any], plan: Plan
) -> None:
    text = client.get(f"/api/jobs/{job['id']}/plan/sequence.csv").text
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == CSV_COLUMNS
    assert text == "".join(sequence_csv(plan.steps))


def test_another_accounts_job_is_not_found(server: LiveServer, job: dict[str, Any]) -> None:
    with server.client(server.state.accounts.create_token("stranger")) as other:
        for path in ("report.html", "report.pdf", "plan.gltf"):
            r = other.get(f"/api/jobs/{job['id']}/{path}")
            assert r.status_code == 404, path
            assert r.headers["content-type"] == "application/problem+json"
    with server.client() as anonymous:
        assert anonymous.get(f"/api/jobs/{job['id']}/report.pdf").status_code == 401


def test_an_unknown_job_is_not_found(client: httpx.Client) -> None:
    r = client.get("/api/jobs/999999/report.html")
    assert r.status_code == 404 and r.json()["code"] == "job-not-found"
