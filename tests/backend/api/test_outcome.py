"""``outcome`` on jobs and plans: a finished run that placed 2 of 3 parts reads "partial — 2 of
3 placed" in the job, in the job list and in the plan, its failure carries the diagnosis in
words, and the OpenAPI document says so."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from backend_helpers import LiveServer, make_settings, upload
from helpers import zip_folder

import planner
from planner.plan import Plan
from planner.run import plan_design
from tests.planner.conftest import write_frame


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """No workers: the plan is made here by the real engine and imported."""
    settings = make_settings(tmp_path_factory.mktemp("outcome"), auth="token", executor="none")
    with LiveServer(settings) as srv:
        yield srv


@pytest.fixture(scope="module")
def fenced(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, Plan]:
    """The frame whose lintel's place is fenced off, and the engine's partial plan of it."""
    root = tmp_path_factory.mktemp("frame")
    data = zip_folder(write_frame(root / "frame", fenced=True), root / "frame.zip").read_bytes()
    plan = plan_design(planner.load_design(data, filename="frame.zip"), {"paths": False})
    assert len(plan.steps) == 2, plan.summary
    return data, plan


def test_a_partial_run_reads_partial_in_the_job_the_list_and_the_plan(
    client: Any, fenced: tuple[bytes, Plan]
) -> None:
    data, plan = fenced
    design = upload(client, data, "frame.zip").json()
    r = client.post(
        "/api/jobs/import",
        data={"design_id": str(design["id"])},
        files={"plan": ("plan.json", plan.to_json(), "application/json")},
    )
    assert r.status_code == 201, r.text
    job = r.json()
    assert job["outcome"]["kind"] == "partial"
    assert job["outcome"]["words"] == "partial — 2 of 3 placed"
    listed = client.get("/api/jobs").json()["data"]
    assert [j["outcome"] for j in listed if j["id"] == job["id"]] == [job["outcome"]]

    doc = client.get(f"/api/jobs/{job['id']}/plan").json()
    assert doc["outcome"] == job["outcome"]
    (failure,) = doc["summary"]["failures"]
    assert failure["element"] == "lintel" and failure["reason"].startswith("P_pose:")
    assert failure["diagnosis"]["words"] == (
        "lintel was not placed: the place of lintel lies in the keep-out zone scaffold."
    )
    assert "keep-out" in failure["diagnosis"]["remedy"]
    (grouped,) = doc["summary"]["diagnoses"]
    assert grouped["elements"] == ["lintel"] and grouped["words"] == failure["diagnosis"]["words"]
    # The document still reads back as the plan it was.
    assert Plan.from_json(client.get(f"/api/jobs/{job['id']}/plan").content) == plan


def test_a_queued_job_has_no_outcome_yet(client: Any, fenced: tuple[bytes, Plan]) -> None:
    design = upload(client, fenced[0], "frame.zip").json()
    job = client.post("/api/jobs", json={"design_id": design["id"]}).json()
    assert job["status"] == "queued" and job["outcome"] is None
    doc = client.get(f"/api/jobs/{job['id']}/plan").json()
    assert doc["status"] == "partial" and doc["outcome"] is None


def test_the_openapi_document_has_the_outcome(client: Any) -> None:
    schemas = client.get("/api/openapi.json").json()["components"]["schemas"]
    assert "outcome" in schemas["JobPublic"]["properties"]
    plans = [k for k in schemas if k.startswith("Plan") and "outcome" in schemas[k]["properties"]]
    assert plans, sorted(schemas)
    kinds = schemas["Outcome"]["properties"]["kind"]["enum"]
    assert kinds == ["complete", "complete_with_supports", "partial", "failed", "cancelled"]
