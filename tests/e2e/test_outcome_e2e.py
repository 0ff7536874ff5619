"""A partial run in a real browser: the real engine plans a frame whose lintel's place is
fenced off (2 of 3 parts), and every page says "partial — 2 of 3 placed", never "succeeded",
with the lintel's diagnosis in words, what to change, and the solver's detail collapsed."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
from frontend_helpers import LiveApp, wait_for, wait_job
from helpers import zip_folder

from tests.planner.conftest import write_frame

pytestmark = pytest.mark.e2e

WORDS = "partial — 2 of 3 placed"
WHY = "lintel was not placed: the place of lintel lies in the keep-out zone scaffold."


@pytest.fixture(scope="module")
def partial_job(server: LiveApp, tmp_path_factory: pytest.TempPathFactory) -> int:
    """The fenced frame, uploaded and planned by the embedded workers to its end."""
    root = tmp_path_factory.mktemp("frame")
    data = zip_folder(write_frame(root / "frame", fenced=True), root / "frame.zip").read_bytes()
    with server.client() as c:
        r = c.post("/api/designs", files={"file": ("frame.zip", data)})
        assert r.status_code == 201, r.text
        r = c.post("/api/jobs", json={"design_id": r.json()["id"], "params": {"paths": False}})
        assert r.status_code == 201, r.text
        job = wait_job(c, int(r.json()["id"]))
    assert job["status"] == "succeeded" and job["outcome"]["words"] == WORDS, job
    return int(job["id"])


def _no_success(page: Any) -> None:
    text = page.locator("body").inner_text()
    assert "succeeded" not in text.lower(), text


@pytest.mark.slow  # the app, a real run and four pages: 50 s
def test_a_partial_job_reads_partial_on_every_page(
    server: LiveApp, partial_job: int, page: Any, shots: Path
) -> None:
    page.goto(f"{server.url}/jobs/{partial_job}")
    badge = page.locator("[data-role=status] .badge")
    wait_for(lambda: badge.inner_text() == WORDS, 30, interval=0.2)
    assert badge.get_attribute("data-outcome") == "partial"
    diagnosis = page.locator("[data-role=diagnoses] .diagnosis")
    diagnosis.first.wait_for()
    assert diagnosis.locator(".words").inner_text() == WHY
    assert "keep-out" in diagnosis.locator(".remedy").inner_text()
    detail = diagnosis.locator("details .detail")
    assert not detail.is_visible()  # collapsed beneath the words
    diagnosis.locator("details summary").click()
    assert detail.inner_text().startswith("P_pose: the target of element 'lintel' is occupied")
    _no_success(page)
    page.screenshot(path=str(shots / "job-partial.png"), full_page=True)

    page.goto(f"{server.url}/plans/{partial_job}")
    page.locator("#steps-table").wait_for()
    assert page.locator("[data-role=outcome] .badge").inner_text() == WORDS
    assert page.locator("#diagnoses .diagnosis .words").inner_text() == WHY
    assert [
        int(t) for t in page.locator("#steps-table tbody td.num:first-child").all_inner_texts()
    ] == [1, 2]
    _no_success(page)

    page.goto(f"{server.url}/")
    row = page.locator(f'tr[data-job="{partial_job}"]')
    row.wait_for()
    assert WORDS in row.inner_text() and "succeeded" not in row.inner_text()

    page.goto(f"{server.url}/viser/jobs/{partial_job}/")
    page.get_by_text(re.compile(r"^" + re.escape(WORDS))).first.wait_for()
    _no_success(page)
