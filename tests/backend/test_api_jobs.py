"""``/api/jobs`` and the plans on a real uvicorn with embedded workers: create, follow the SSE
stream to the end, reconnect with Last-Event-ID, fetch the plan, steps and CSV; cancel; errors.

The planning child runs the engine named by the settings. ``planner.run.plan_design`` does not
exist yet, so most tests run the contract stand-in (``standin_engine.py``); the same flow on
the real engine is in :func:`test_real_engine_plans_each_small_design`, skipped until it lands.
"""

from __future__ import annotations

import csv
import importlib.util
import io
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import httpx
import pytest
from backend_helpers import (
    LiveServer,
    child_pids,
    make_settings,
    read_events,
    sample_files,
    shared_designs,
    upload,
    wait_for,
    wait_job,
    wall_zip,
)

REAL_ENGINE = importlib.util.find_spec("planner.run") is not None
REAL_ENGINE_REASON = (
    "planner.run.plan_design does not exist yet (Engine IV); this test runs the real engine"
)


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    tmp = tmp_path_factory.mktemp("jobs")
    settings = make_settings(tmp, auth="token", executor="embedded", workers=3, max_active_jobs=12)
    with LiveServer(settings) as srv:
        yield srv


@pytest.fixture
def client(server: LiveServer, request: pytest.FixtureRequest) -> Iterator[httpx.Client]:
    token = server.state.accounts.create_token(f"user-{request.node.name}")
    with server.client(token) as c:
        yield c


def _design(
    client: httpx.Client, data: bytes, filename: str = "w.zip", **form: str
) -> dict[str, Any]:
    r = upload(client, data, filename, **form)
    assert r.status_code == 201, r.text
    design: dict[str, Any] = r.json()
    return design


def _job(client: httpx.Client, design_id: int, **params: Any) -> dict[str, Any]:
    r = client.post("/api/jobs", json={"design_id": design_id, "params": params})
    assert r.status_code == 201, r.text
    job: dict[str, Any] = r.json()
    return job


def _check_plan(client: httpx.Client, job_id: int, elements: int) -> dict[str, Any]:
    plan: dict[str, Any] = client.get(f"/api/jobs/{job_id}/plan").json()
    assert plan["format"] == "montage.plan/1" and plan["status"] == "complete"
    orders = [st["order"] for st in plan["steps"]]
    assert orders == list(range(elements))  # every step once, in order
    assert len({st["element"] for st in plan["steps"]}) == elements
    assert plan["summary"]["parts_placed"] == elements
    rows = list(csv.reader(io.StringIO(client.get(f"/api/jobs/{job_id}/plan/sequence.csv").text)))
    assert rows[0][:2] == ["order", "element"] and len(rows) == elements + 1
    assert [r[1] for r in rows[1:]] == [st["element"] for st in plan["steps"]]
    return plan


def _designs() -> list[tuple[str, str, bytes, dict[str, str]]]:
    real = [d for d in shared_designs() if d[0].endswith("/folder")]
    samples: list[tuple[str, str, bytes, dict[str, str]]] = [
        (p.name, p.name, p.read_bytes(), {}) for p in sample_files() if "pavilion" not in p.name
    ]
    return [("wall-3x2", "w.zip", wall_zip(3, 2), {}), *real, *samples]


def _plan_one(
    client: httpx.Client, key: str, filename: str, data: bytes, form: dict[str, str]
) -> str:
    design = _design(client, data, filename, **form)
    n_max = 1 if design["elements"] < 20 else 4
    job = _job(client, design["id"], n_max=n_max)
    assert job["status"] == "queued" and job["progress"]["total"] == design["elements"], key
    events = read_events(client, job["id"], timeout=300)
    types = [e[1] for e in events]
    assert [e[0] for e in events] == list(range(1, len(events) + 1)), key
    assert types[0] == "job_queued" and types[-1] == "job_finished", key
    assert "subgoal_solved" in types and events[-1][2]["status"] == "succeeded", (key, events[-1])
    solved = [s for e in events if e[1] == "subgoal_solved" for s in e[2]["steps"]]
    assert [s["order"] for s in solved] == list(range(design["elements"])), key
    final = client.get(f"/api/jobs/{job['id']}").json()
    assert final["status"] == "succeeded" and final["progress"]["fraction"] == 1.0, key
    assert final["events"] == len(events), key
    plan = _check_plan(client, job["id"], design["elements"])
    assert plan["design_hash"] == design["content_hash"], key
    assert plan["parameters"]["n_max"] == n_max, key
    return key


def test_plan_every_design_following_its_stream(client: httpx.Client) -> None:
    """Each real design and each small sample: upload, create a job, follow its stream to the
    end, fetch the plan. They run at once (as users would), which also keeps the test short."""
    designs = _designs()
    with ThreadPoolExecutor(len(designs)) as pool:
        done = list(pool.map(lambda d: _plan_one(client, *d), designs))
    assert done == [d[0] for d in designs]


def test_stream_resumes_after_last_event_id(client: httpx.Client) -> None:
    design = _design(client, wall_zip(3, 1, names=["slow0", "slow1", "slow2"]))
    job = _job(client, design["id"])
    head = read_events(client, job["id"], limit=3)
    assert [e[0] for e in head] == [1, 2, 3]
    tail = read_events(client, job["id"], last_event_id=head[-1][0])
    whole = read_events(client, job["id"])  # after the end: every stored event, then it closes
    assert head + tail == whole
    assert whole[-1][1] == "job_finished"
    via_query = client.get(f"/api/jobs/{job['id']}/events", params={"after": len(whole) - 1})
    assert via_query.text.count("event: job_finished") == 1 and "id: 1\n" not in via_query.text
    bad = client.get(f"/api/jobs/{job['id']}/events", headers={"Last-Event-ID": "soon"})
    assert bad.status_code == 422


def test_partial_plan_while_running_then_cancel(client: httpx.Client) -> None:
    names = [f"slow{i}" for i in range(8)]
    design = _design(client, wall_zip(4, 2, names=names))
    job = _job(client, design["id"])
    wait_for(lambda: client.get(f"/api/jobs/{job['id']}").json()["progress"]["placed"] >= 2)
    partial = client.get(f"/api/jobs/{job['id']}/plan").json()
    assert partial["status"] == "partial" and 2 <= len(partial["steps"]) < 8
    assert partial["summary"]["parts_total"] == 8
    assert child_pids(job["id"])
    r = client.post(f"/api/jobs/{job['id']}/cancel")
    assert r.status_code == 202 and r.json()["cancel_requested"]
    done = wait_job(client, job["id"], timeout=20)
    assert done["status"] == "cancelled"
    assert not child_pids(job["id"])
    events = read_events(client, job["id"])
    assert events[-1][1] == "job_finished" and events[-1][2]["status"] == "cancelled"
    assert "job_cancel_requested" in [e[1] for e in events]
    plan = client.get(f"/api/jobs/{job['id']}/plan").json()
    assert plan["status"] == "cancelled" and len(plan["steps"]) < 8
    assert [s["order"] for s in plan["steps"]] == list(range(len(plan["steps"])))
    assert client.post(f"/api/jobs/{job['id']}/cancel").status_code == 202  # idempotent


def test_an_engine_error_fails_the_job_with_its_message(client: httpx.Client) -> None:
    design = _design(client, wall_zip(3, 1, names=["a", "raise-error", "c"]))
    job = _job(client, design["id"])
    done = wait_job(client, job["id"])
    assert done["status"] == "failed" and done["attempts"] == 1  # not retried: it would fail again
    assert done["error"]["code"] == "engine-error"
    assert "raise-error" in done["error"]["detail"]
    plan = client.get(f"/api/jobs/{job['id']}/plan").json()
    placed = [s["element"] for s in plan["steps"]]
    assert plan["status"] == "failed" and "raise-error" not in placed and len(placed) == 2


def test_steps_come_in_pages_with_or_without_trajectories(client: httpx.Client) -> None:
    design = _design(client, wall_zip(3, 2))
    job = _job(client, design["id"], n_max=3)
    wait_job(client, job["id"])
    page = client.get(f"/api/jobs/{job['id']}/plan/steps", params={"offset": 2, "limit": 3}).json()
    assert page["count"] == 6 and [s["order"] for s in page["data"]] == [2, 3, 4]
    assert page["data"][0]["trajectories"]
    light = client.get(
        f"/api/jobs/{job['id']}/plan/steps", params={"limit": 500, "trajectories": "false"}
    ).json()
    assert len(light["data"]) == 6 and all(not s["trajectories"] for s in light["data"])


def test_job_requests_are_validated(client: httpx.Client) -> None:
    design = _design(client, wall_zip(2, 1))
    for body in (
        {"design_id": design["id"], "params": {"n_max": 0}},
        {"design_id": design["id"], "params": {"stability": "wobbly"}},
        {"design_id": design["id"], "params": {"colour": "red"}},
        {"design_id": 0},
        {"design": design["id"]},
    ):
        r = client.post("/api/jobs", json=body)
        assert r.status_code == 422 and r.json()["code"] == "request-invalid", body
    r = client.post("/api/jobs", json={"design_id": design["id"] + 10_000})
    assert r.status_code == 404 and r.json()["code"] == "design-not-found"


def test_the_active_job_limit_is_per_account(server: LiveServer, client: httpx.Client) -> None:
    design = _design(client, wall_zip(2, 1, names=["slow0", "slow1"]))
    limit = server.settings.max_active_jobs
    jobs = [_job(client, design["id"]) for _ in range(limit)]
    r = client.post("/api/jobs", json={"design_id": design["id"]})
    assert r.status_code == 429 and r.json()["code"] == "too-many-jobs"
    assert r.json()["limit"] == limit
    listed = client.get("/api/jobs", params={"design_id": design["id"], "limit": 500}).json()
    assert listed["count"] == limit
    assert [j["id"] for j in listed["data"]] == [j["id"] for j in jobs][::-1]
    assert client.get("/api/jobs", params={"status": "bogus"}).status_code == 422
    for j in jobs:
        client.post(f"/api/jobs/{j['id']}/cancel")
    for j in jobs:
        wait_job(client, j["id"])
    assert client.post("/api/jobs", json={"design_id": design["id"]}).status_code == 201


def test_nobody_reads_or_cancels_another_accounts_job(
    server: LiveServer, client: httpx.Client
) -> None:
    design = _design(client, wall_zip(2, 1))
    job = _job(client, design["id"])
    with server.client(server.state.accounts.create_token("eve")) as eve:
        for method, path in (
            ("GET", ""),
            ("POST", "/cancel"),
            ("GET", "/events"),
            ("GET", "/plan"),
            ("GET", "/plan/steps"),
            ("GET", "/plan/sequence.csv"),
        ):
            r = eve.request(method, f"/api/jobs/{job['id']}{path}")
            assert r.status_code == 404 and r.json()["code"] == "job-not-found", (method, path)
        assert eve.get("/api/jobs").json()["count"] == 0
    assert wait_job(client, job["id"])["status"] == "succeeded"


@pytest.fixture(scope="module")
def real_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    if not REAL_ENGINE:
        pytest.skip(REAL_ENGINE_REASON)
    tmp = tmp_path_factory.mktemp("real")
    settings = make_settings(
        tmp, executor="embedded", engine="planner.run:plan_design", lease_seconds=30.0
    )
    with LiveServer(settings) as srv:
        yield srv


def _tower_zip() -> bytes:
    """Three stacked blocks and one beside them: small enough for the real engine in CI."""
    import json
    import zipfile

    from helpers import box, obj_bytes

    meshes = {
        "a": box((0.6, 0.4, 0.3), (0, 0, 0.15)),
        "b": box((0.6, 0.4, 0.3), (0, 0, 0.45)),
        "c": box((0.6, 0.4, 0.3), (0, 0, 0.75)),
        "d": box((0.6, 0.4, 0.3), (1.5, 0, 0.15)),
    }
    doc = {
        "name": "tower",
        "material": "stone",
        "site": {"ground_z": 0},
        "elements": [{"id": k, "mesh": f"meshes/{k}.obj"} for k in meshes],
    }
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("design.json", json.dumps(doc))
        for k, m in meshes.items():
            zf.writestr(f"meshes/{k}.obj", obj_bytes(m))
    return buf.getvalue()


@pytest.mark.skipif(not REAL_ENGINE, reason=REAL_ENGINE_REASON)
@pytest.mark.parametrize("stability", ["neighbors", "statics"])
def test_real_engine_plans_a_small_design(real_server: LiveServer, stability: str) -> None:
    with real_server.client(timeout=600) as c:
        design = _design(c, _tower_zip(), "tower.zip")
        r = c.post(
            "/api/jobs",
            json={
                "design_id": design["id"],
                "params": {"stability": stability, "paths": False, "t_subgoal": 30},
            },
        )
        assert r.status_code == 201, r.text
        job = r.json()
        events = read_events(c, job["id"], timeout=600)
        assert events[-1][1] == "job_finished" and events[-1][2]["status"] == "succeeded"
        plan = _check_plan(c, job["id"], design["elements"])
        order = [st["element"] for st in plan["steps"]]
        assert order.index("a") < order.index("b") < order.index("c")
