"""``/api/jobs`` and the plans on a real uvicorn with embedded workers: create, follow the SSE
stream to the end, reconnect with Last-Event-ID, fetch the plan, steps and CSV; cancel; errors.

The planning children run the real engine (``planner.run.plan_design``) with ``paths: false``
(P_stab, P_pose, P_seq per element) on tiny designs generated here; the plans are checked for
real content (each element once, no block before the one below it, both agents' motions).
Only the 'engine error' path uses an injected failure (:mod:`failing_engine`).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest
from backend_helpers import (
    FAILING_ENGINE,
    FAST,
    TOWER_BELOW,
    LiveServer,
    check_real_steps,
    child_pids,
    make_settings,
    read_events,
    sample_files,
    shared_designs,
    stack_below,
    stack_zip,
    tower_zip,
    upload,
    wait_for,
    wait_job,
    wall_zip,
)

#: Seconds a tiny real job may take on a loaded 2-core machine (child start-up included).
JOB_TIMEOUT = 180


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    tmp = tmp_path_factory.mktemp("jobs")
    settings = make_settings(tmp, auth="token", executor="embedded", workers=3, max_active_jobs=12)
    with LiveServer(settings) as srv:
        yield srv


def _design(
    client: httpx.Client, data: bytes, filename: str = "w.zip", **form: str
) -> dict[str, Any]:
    r = upload(client, data, filename, **form)
    assert r.status_code == 201, r.text
    design: dict[str, Any] = r.json()
    return design


def _job(client: httpx.Client, design_id: int, **params: Any) -> dict[str, Any]:
    r = client.post("/api/jobs", json={"design_id": design_id, "params": {**FAST, **params}})
    assert r.status_code == 201, r.text
    job: dict[str, Any] = r.json()
    return job


def _check_plan(
    client: httpx.Client, job_id: int, elements: set[str], below: dict[str, str]
) -> dict[str, Any]:
    """The finished job's plan is complete and real; its CSV lists the same sequence."""
    plan: dict[str, Any] = client.get(f"/api/jobs/{job_id}/plan").json()
    assert plan["format"] == "montage.plan/1" and plan["status"] == "complete", plan["summary"]
    check_real_steps(plan["steps"], elements, below)
    summary = plan["summary"]
    assert summary["parts_placed"] == summary["parts_total"] == len(elements)
    assert summary["subgoals"] == len(summary["horizon"]) >= 1 and not summary["failures"]
    assert summary["planning_seconds"] > 0 and summary["construction_seconds"] > 0
    assert set(summary["bound_seconds"]) >= {"stab", "pose", "seq"}
    rows = list(csv.reader(io.StringIO(client.get(f"/api/jobs/{job_id}/plan/sequence.csv").text)))
    assert rows[0][:2] == ["step", "element"] and len(rows) == len(elements) + 1
    assert [r[1] for r in rows[1:]] == [st["element"] for st in plan["steps"]]
    assert all(r[3] == "crane mobile" and float(r[4]) > 0 for r in rows[1:])
    return plan


@dataclass(frozen=True)
class TowerRun:
    """One real job on :func:`tower_zip`, its stream read live in two pieces."""

    client: httpx.Client
    design: dict[str, Any]
    job: dict[str, Any]
    head: list[tuple[int, str, dict[str, Any]]]
    tail: list[tuple[int, str, dict[str, Any]]]


@pytest.fixture(scope="module")
def tower(server: LiveServer) -> Iterator[TowerRun]:
    """The tower planned once for the tests that read a finished job: the stream is read while
    the job runs (three events, then reconnect after the last one seen) until it ends."""
    token = server.state.accounts.create_token("tower-owner")
    with server.client(token, timeout=JOB_TIMEOUT) as c:
        design = _design(c, tower_zip(), "tower.zip")
        job = _job(c, design["id"])
        head = read_events(c, job["id"], limit=3)
        tail = read_events(c, job["id"], last_event_id=head[-1][0], timeout=JOB_TIMEOUT)
        yield TowerRun(c, design, job, head, tail)


def test_a_job_follows_its_stream_to_the_end_and_its_plan_is_real(tower: TowerRun) -> None:
    c, design, job = tower.client, tower.design, tower.job
    assert job["status"] == "queued" and job["progress"]["total"] == 4
    events = tower.head + tower.tail
    types = [e[1] for e in events]
    assert [e[0] for e in events] == list(range(1, len(events) + 1))
    assert types[0] == "job_queued" and types[1] == "job_started" and types[-1] == "job_finished"
    assert events[-1][2]["status"] == "succeeded" and events[-1][2]["placed"] == 4
    # The engine's own events come through in its order.
    engine = [t for t in types if not t.startswith("job_") and t != "progress"]
    assert engine[0] == "started" and engine[-1] == "finished", engine
    assert engine.count("subgoal_started") == engine.count("subgoal_solved") == 4, engine
    solved = [s for e in events if e[1] == "subgoal_solved" for s in e[2]["steps"]]
    assert [s["order"] for s in solved] == [0, 1, 2, 3]
    final = c.get(f"/api/jobs/{job['id']}").json()
    assert final["status"] == "succeeded" and final["progress"]["fraction"] == 1.0
    assert final["events"] == len(events) and final["attempts"] == 1
    plan = _check_plan(c, job["id"], set("abcd"), TOWER_BELOW)
    assert [st["element"] for st in plan["steps"]] == [s["element"] for s in solved]
    assert plan["design_hash"] == design["content_hash"]
    assert plan["parameters"]["paths"] is False and plan["parameters"]["stability"] == "neighbors"


def test_stream_resumes_after_last_event_id(tower: TowerRun) -> None:
    c, job = tower.client, tower.job
    assert [e[0] for e in tower.head] == [1, 2, 3]
    whole = read_events(c, job["id"])  # after the end: every stored event, then it closes
    assert tower.head + tower.tail == whole
    assert whole[-1][1] == "job_finished"
    via_query = c.get(f"/api/jobs/{job['id']}/events", params={"after": len(whole) - 1})
    assert via_query.text.count("event: job_finished") == 1 and "id: 1\n" not in via_query.text
    bad = c.get(f"/api/jobs/{job['id']}/events", headers={"Last-Event-ID": "soon"})
    assert bad.status_code == 422


def test_steps_come_in_pages_with_or_without_trajectories(tower: TowerRun) -> None:
    c, job = tower.client, tower.job
    page = c.get(f"/api/jobs/{job['id']}/plan/steps", params={"offset": 1, "limit": 2}).json()
    assert page["count"] == 4 and [s["order"] for s in page["data"]] == [1, 2]
    assert {tr["agent"] for tr in page["data"][0]["trajectories"]} == {"crane", "mobile"}
    light = c.get(
        f"/api/jobs/{job['id']}/plan/steps", params={"limit": 500, "trajectories": "false"}
    ).json()
    assert len(light["data"]) == 4 and all(not s["trajectories"] for s in light["data"])
    assert all(s["actions"] and s["timings"] for s in light["data"])


def test_nobody_reads_or_cancels_another_accounts_job(server: LiveServer, tower: TowerRun) -> None:
    job = tower.job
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
    assert tower.client.get(f"/api/jobs/{job['id']}").json()["status"] == "succeeded"


def test_partial_plan_while_running_then_cancel(client: httpx.Client) -> None:
    # Tall enough that the run is still going when the cancel arrives, on a loaded machine
    # too (with 8 blocks a starved test process once saw the run finish first).
    n = 24
    design = _design(client, stack_zip(n))
    job = _job(client, design["id"])
    wait_for(
        lambda: client.get(f"/api/jobs/{job['id']}").json()["progress"]["placed"] >= 2,
        timeout=JOB_TIMEOUT,
    )
    partial = client.get(f"/api/jobs/{job['id']}/plan").json()
    assert partial["status"] == "partial" and 2 <= len(partial["steps"]) < n
    assert partial["summary"]["parts_total"] == n
    placed = {st["element"] for st in partial["steps"]}
    check_real_steps(
        partial["steps"], placed, {k: v for k, v in stack_below(n).items() if k in placed}
    )
    assert child_pids(job["id"])
    r = client.post(f"/api/jobs/{job['id']}/cancel")
    assert r.status_code == 202 and r.json()["cancel_requested"]
    done = wait_job(client, job["id"], timeout=30)
    assert done["status"] == "cancelled"
    assert not child_pids(job["id"])
    events = read_events(client, job["id"])
    assert events[-1][1] == "job_finished" and events[-1][2]["status"] == "cancelled"
    assert "job_cancel_requested" in [e[1] for e in events]
    plan = client.get(f"/api/jobs/{job['id']}/plan").json()
    assert plan["status"] == "cancelled" and len(plan["steps"]) < n
    assert [s["order"] for s in plan["steps"]] == list(range(len(plan["steps"])))
    assert client.post(f"/api/jobs/{job['id']}/cancel").status_code == 202  # idempotent


def test_an_engine_error_fails_the_job_with_its_message(tmp_path: Path) -> None:
    """The real engine raises only on a bug, so this one is injected (:mod:`failing_engine`):
    the steps solved before the error are kept, the job fails with the engine's message."""
    settings = make_settings(tmp_path, engine=FAILING_ENGINE)
    with LiveServer(settings) as srv, srv.client(timeout=60) as c:
        design = _design(c, stack_zip(3, names=["a", "raise-error", "c"]))
        job = _job(c, design["id"])
        done = wait_job(c, job["id"], timeout=JOB_TIMEOUT)
        assert done["status"] == "failed" and done["attempts"] == 1  # not retried
        assert done["error"]["code"] == "engine-error"
        assert (
            "RuntimeError" in done["error"]["detail"] and "raise-error" in done["error"]["detail"]
        )
        plan = c.get(f"/api/jobs/{job['id']}/plan").json()
        assert plan["status"] == "failed" and [s["element"] for s in plan["steps"]] == ["a"]
        check_real_steps(plan["steps"], {"a"}, {})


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
    design = _design(client, tower_zip())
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
        assert wait_job(client, j["id"], timeout=30)["status"] in ("cancelled", "succeeded")
    assert client.post("/api/jobs", json={"design_id": design["id"]}).status_code == 201


@pytest.mark.parametrize("stability", ["neighbors", "statics"])
def test_the_real_engine_plans_a_stack_with_either_stability(
    client: httpx.Client, stability: str
) -> None:
    design = _design(client, stack_zip(4), "stack.zip")
    job = _job(client, design["id"], stability=stability)
    events = read_events(client, job["id"], timeout=JOB_TIMEOUT)
    assert events[-1][1] == "job_finished" and events[-1][2]["status"] == "succeeded", events[-1]
    plan = _check_plan(client, job["id"], {f"s{i}" for i in range(4)}, stack_below(4))
    assert plan["parameters"]["stability"] == stability
    if stability == "statics":
        assert all(st["stable"] is True and st["psi"] is not None for st in plan["steps"])


def _big_designs() -> list[tuple[str, str, bytes, dict[str, str]]]:
    """Every sample (the pavilion first: its upload is the longest) and each real design
    from both its layouts."""
    samples: list[tuple[str, str, bytes, dict[str, str]]] = [
        (p.name, p.name, p.read_bytes(), {})
        for p in sorted(sample_files(), key=lambda p: "pavilion" not in p.name)
    ]
    return [*samples, *shared_designs()]


#: Budget of each run of :func:`test_every_sample_and_shared_design_plans_within_a_budget`, s.
BIG_BUDGET = 20


def _plan_big(
    client: httpx.Client, key: str, filename: str, data: bytes, form: dict[str, str]
) -> str:
    # Eleven uploads at once: the server reads each (meshes, contact search) on its CPU, so on a
    # loaded machine the last answers after minutes, not within the client's default 60 s.
    r = client.post(
        "/api/designs", files={"file": (filename, data)}, data=form, timeout=JOB_TIMEOUT
    )
    assert r.status_code == 201, (key, r.text)
    design: dict[str, Any] = r.json()
    # The pavilion's first subgoal comes after loading 376 meshes and building P_seq's NLP.
    budget = 3 * BIG_BUDGET if design["elements"] > 200 else BIG_BUDGET
    job = _job(client, design["id"], time_limit_s=budget)
    # Eleven jobs share three workers: one may wait for three rounds of the others.
    events = read_events(client, job["id"], timeout=JOB_TIMEOUT + 4 * BIG_BUDGET)
    assert [e[0] for e in events] == list(range(1, len(events) + 1)), key
    assert events[-1][1] == "job_finished" and events[-1][2]["status"] == "succeeded", key
    plan = client.get(f"/api/jobs/{job['id']}/plan").json()
    assert plan["status"] in ("complete", "partial"), (key, plan["summary"])
    steps = plan["steps"]
    assert [st["order"] for st in steps] == list(range(len(steps))), key
    assert len({st["element"] for st in steps}) == len(steps), key
    for st in steps:
        assert {tr["agent"] for tr in st["trajectories"]} == {"crane", "mobile"}, key
    assert plan["summary"]["parts_total"] == design["elements"], key
    assert plan["summary"]["parts_placed"] == len(steps) >= 1, (key, plan["summary"])
    return key


@pytest.mark.slow  # eleven designs of 15 to 376 elements, each run stopped at its budget
def test_every_sample_and_shared_design_plans_within_a_budget(client: httpx.Client) -> None:
    """Each sample, the 376-part pavilion among them, and each real design from its folder
    and from its GLB: upload, create a job with a time limit, follow its stream to the end,
    fetch the (possibly partial) plan, which places at least one part."""
    designs = _big_designs()
    with ThreadPoolExecutor(len(designs)) as pool:
        done = list(pool.map(lambda d: _plan_big(client, *d), designs))
    assert done == [d[0] for d in designs]
