"""``POST /api/jobs/import`` and ``montage import``: a plan the real engine made offline (as
``montage plan`` does on a workstation) becomes a finished job of its design, read back through
the plan, steps, CSV, event and report routes exactly as a planned job is; plans of another
design, naming unknown elements, or not plans at all are refused as problems in words."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from backend_helpers import LiveServer, make_settings, read_events, stack_zip, upload

import planner
from backend.cli import main
from planner.export import sequence_csv
from planner.plan import Plan
from planner.run import PlannerParams, plan_design

#: The stack planned offline, and a design it was not made for.
STACK = ["a", "b", "c"]
OTHER = ["x", "y"]


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """Token auth, no workers: nothing is planned here, everything is imported."""
    settings = make_settings(tmp_path_factory.mktemp("import"), auth="token", executor="none")
    with LiveServer(settings) as srv:
        yield srv


@pytest.fixture(scope="module")
def offline() -> tuple[bytes, Plan]:
    """The stack's bundle and the plan the real engine makes of it (no motion paths)."""
    data = stack_zip(len(STACK), names=STACK, name="offline-stack")
    design = planner.load_design(data, filename="stack.zip")
    plan = plan_design(design, {"paths": False, "t_subgoal": 30})
    assert plan.status == "complete" and len(plan.steps) == len(STACK), plan.summary
    return data, plan


def _design(client: httpx.Client, data: bytes) -> dict[str, Any]:
    r = upload(client, data, "stack.zip")
    assert r.status_code == 201, r.text
    design: dict[str, Any] = r.json()
    return design


def _import(client: httpx.Client, design_id: int, body: bytes | str) -> httpx.Response:
    return client.post(
        "/api/jobs/import",
        data={"design_id": str(design_id)},
        files={"plan": ("plan.json", body, "application/json")},
    )


def _problem(r: httpx.Response, status: int, code: str) -> str:
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == "application/problem+json"
    doc = r.json()
    assert doc["code"] == code, doc
    detail: str = doc["detail"]
    return detail


def test_an_imported_plan_reads_back_as_a_planned_jobs(
    client: httpx.Client, offline: tuple[bytes, Plan]
) -> None:
    data, plan = offline
    design = _design(client, data)
    r = _import(client, design["id"], plan.to_json())
    assert r.status_code == 201, r.text
    job = r.json()
    assert r.headers["location"] == f"/api/jobs/{job['id']}"
    assert job["design_id"] == design["id"] and job["status"] == "succeeded"
    assert job["params"] == PlannerParams.model_validate(plan.parameters).model_dump()
    assert job["params"]["paths"] is False and job["error"] is None
    assert job["progress"]["placed"] == job["progress"]["total"] == len(STACK)
    assert client.get(f"/api/jobs/{job['id']}").json() == job

    back = Plan.from_json(client.get(f"/api/jobs/{job['id']}/plan").content)
    assert back == plan
    steps = client.get(f"/api/jobs/{job['id']}/plan/steps", params={"limit": 500}).json()
    assert steps["count"] == len(plan.steps)
    assert steps["data"] == [st.model_dump(mode="json") for st in plan.steps]
    csv_text = client.get(f"/api/jobs/{job['id']}/plan/sequence.csv").text
    assert csv_text == "".join(sequence_csv(plan.steps))

    events = read_events(client, job["id"])
    assert [e[1] for e in events] == ["job_imported", "job_finished"]
    assert events[0][2]["detail"] == "imported from a file"
    assert events[0][2]["filename"] == "plan.json"
    assert events[1][2]["status"] == "succeeded"
    listed = client.get("/api/jobs", params={"design_id": design["id"]}).json()
    assert [j["id"] for j in listed["data"]] == [job["id"]]

    report = client.get(f"/api/jobs/{job['id']}/report.html")
    assert report.status_code == 200, report.text
    assert all(f'<td class="part">{e}</td>' in report.text for e in STACK)


def test_a_partial_plan_succeeds_and_keeps_its_status(
    client: httpx.Client, offline: tuple[bytes, Plan]
) -> None:
    data, plan = offline
    design = _design(client, data)
    partial = plan.model_copy(
        update={
            "status": "partial",
            "steps": plan.steps[:1],
            "summary": plan.summary.model_copy(update={"parts_placed": 1}),
        }
    )
    r = _import(client, design["id"], partial.to_json())
    assert r.status_code == 201, r.text
    assert r.json()["status"] == "succeeded"
    back = Plan.from_json(client.get(f"/api/jobs/{r.json()['id']}/plan").content)
    assert back.status == "partial" and back == partial


def test_a_plan_of_another_design_is_refused(
    client: httpx.Client, offline: tuple[bytes, Plan]
) -> None:
    _, plan = offline
    other = _design(client, stack_zip(len(OTHER), names=OTHER, name="other"))
    detail = _problem(_import(client, other["id"], plan.to_json()), 422, "plan-design-mismatch")
    assert detail.startswith(
        f"the plan was made for design 'offline-stack' (hash {plan.design_hash[:12]}…), "
        f"not for 'other' (id {other['id']}"
    )
    assert client.get("/api/jobs", params={"design_id": other["id"]}).json()["count"] == 0


def test_steps_naming_elements_the_design_lacks_are_refused(
    client: httpx.Client, offline: tuple[bytes, Plan]
) -> None:
    data, plan = offline
    design = _design(client, data)
    renamed = plan.steps[1].model_copy(update={"element": "zz"})
    bad = plan.model_copy(update={"steps": [plan.steps[0], renamed, *plan.steps[2:]]})
    r = _import(client, design["id"], bad.to_json())
    detail = _problem(r, 422, "plan-element-unknown")
    assert "names element 'zz', which design 'offline-stack'" in detail
    assert r.json()["element"] == "zz"
    twice = plan.model_copy(update={"steps": [plan.steps[0], *plan.steps]})
    detail = _problem(_import(client, design["id"], twice.to_json()), 422, "plan-steps-repeated")
    assert detail == "more than one step of the plan has order 0"


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ('{"format": "montage.plan/1", ', "the plan file is not JSON: "),
        (b"\xff\xfe\x00garbage", "the plan file is not JSON: "),
        ("[1, 2]", "is not a montage.plan/1 plan (1 error(s)): the document: Input should be"),
        ('{"format": "montage.plan/2"}', "is not a montage.plan/1 plan"),
    ],
)
def test_a_file_that_is_no_plan_is_a_problem_in_words(
    client: httpx.Client, offline: tuple[bytes, Plan], body: str | bytes, words: str
) -> None:
    design = _design(client, offline[0])
    assert words in _problem(_import(client, design["id"], body), 422, "plan-invalid")


def test_a_non_finite_number_is_refused(client: httpx.Client, offline: tuple[bytes, Plan]) -> None:
    data, plan = offline
    design = _design(client, data)
    for number in ("NaN", "1e999"):
        text = re.sub(r'"psi":[^,}]+', f'"psi":{number}', plan.to_json(), count=1)
        assert "not finite" in _problem(_import(client, design["id"], text), 422, "plan-invalid")


def test_only_the_designs_owner_imports(
    server: LiveServer, client: httpx.Client, offline: tuple[bytes, Plan]
) -> None:
    data, plan = offline
    design = _design(client, data)
    with server.client(server.state.accounts.create_token("stranger")) as other:
        r = _import(other, design["id"], plan.to_json())
        assert _problem(r, 404, "design-not-found") == f"no design with id {design['id']}"
    with server.client() as anonymous:
        assert _import(anonymous, design["id"], plan.to_json()).status_code == 401
    assert client.get("/api/jobs", params={"design_id": design["id"]}).json()["count"] == 0


def test_the_upload_limit_applies(tmp_path: Path, offline: tuple[bytes, Plan]) -> None:
    data, plan = offline
    settings = make_settings(tmp_path, executor="none", max_upload_bytes=len(data) + 1000)
    assert len(plan.to_json()) > settings.max_upload_bytes
    with LiveServer(settings) as srv, srv.client() as c:
        design = _design(c, data)
        _problem(_import(c, design["id"], plan.to_json()), 413, "upload-too-large")


def test_the_import_route_is_post_only(client: httpx.Client) -> None:
    r = client.get("/api/jobs/import")
    assert r.status_code == 405 and r.headers["allow"] == "POST"
    assert r.headers["content-type"] == "application/problem+json"


def test_montage_import_stores_the_plan(
    server: LiveServer,
    client: httpx.Client,
    offline: tuple[bytes, Plan],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    data, plan = offline
    design = _design(client, data)
    path = tmp_path / "plan.json"
    path.write_text(plan.to_json())
    token = client.headers["authorization"].removeprefix("Bearer ")
    args = ["import", str(path), "--design-id", str(design["id"]), "--server", server.url]
    assert main([*args, "--token", token]) == 0
    out = capsys.readouterr().out
    (job,) = client.get("/api/jobs", params={"design_id": design["id"]}).json()["data"]
    assert out.startswith(f"job {job['id']} succeeded: {server.url}/api/jobs/{job['id']}")
    assert Plan.from_json(client.get(f"/api/jobs/{job['id']}/plan").content) == plan
    assert main(args) == 1
    assert "refused (401)" in capsys.readouterr().err
