"""The architect's path in a real browser: upload, plan, watch, review, compare.

Planning runs the real engine on the committed samples without paths (``paths: false``): the
arch (15 parts, a few seconds a plan) and, for the live review, the wall (40 parts, half a
minute), so that the structure is seen growing while the planner works.
"""

from __future__ import annotations

import base64
import re
from pathlib import Path
from typing import Any

import pytest
from frontend_helpers import REPO, LiveApp, wait_for, wait_job, zip_bundle
from helpers import box

pytestmark = pytest.mark.e2e

SAMPLES = REPO / "samples"
PLACED = re.compile(r"^Placed (\d+) / (\d+)$")


def _upload(server: LiveApp, path: Path) -> int:
    with server.client() as c:
        r = c.post("/api/designs", files={"file": (path.name, path.read_bytes())})
        assert r.status_code == 201, r.text
        return int(r.json()["id"])


def _start(server: LiveApp, design: int, **params: Any) -> int:
    with server.client() as c:
        r = c.post("/api/jobs", json={"design_id": design, "params": {"paths": False, **params}})
        assert r.status_code == 201, r.text
        return int(r.json()["id"])


@pytest.fixture(scope="module")
def arch(server: LiveApp) -> int:
    """The arch sample, stored."""
    return _upload(server, SAMPLES / "arch-15.zip")


@pytest.fixture(scope="module")
def arch_statics(server: LiveApp, arch: int) -> int:
    """A ψ_statics plan of the arch, started when first asked for: the second worker plans it
    while the browser starts a ψ_neighbors plan from the page."""
    return _start(server, arch, stability="statics")


def _neighbors_plan(server: LiveApp, design: int) -> int:
    """A finished ψ_neighbors plan of the design (the one planned from the page, or a new one)."""
    with server.client() as c:
        jobs = c.get("/api/jobs", params={"design_id": design}).json()["data"]
        found = [
            j["id"]
            for j in jobs
            if j["params"]["stability"] == "neighbors" and j["status"] != "failed"
        ]
        job = found[0] if found else _start(server, design)
        assert wait_job(c, job)["status"] == "succeeded"
        return int(job)


def _drop(page: Any, name: str, data: bytes) -> None:
    """Drop a file on the upload page's drop zone, as a drag from the desktop does."""
    page.evaluate(
        """([b64, name]) => {
            const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
            const dt = new DataTransfer();
            dt.items.add(new File([bytes], name));
            const zone = document.getElementById("dropzone");
            for (const type of ["dragover", "drop"]) {
              const init = { dataTransfer: dt, bubbles: true, cancelable: true };
              zone.dispatchEvent(new DragEvent(type, init));
            }
        }""",
        [base64.b64encode(data).decode(), name],
    )


def _placed(page: Any) -> tuple[int, int]:
    """(k, n) of the review's "Placed k / n"."""
    text = page.locator("strong", has_text=PLACED).first.inner_text()
    m = PLACED.match(text.strip())
    assert m, text
    return int(m.group(1)), int(m.group(2))


def _drawn(page: Any, frames: int = 30) -> None:
    """Wait until the browser has drawn ``frames`` more animation frames: software WebGL
    draws viser's scene a frame at a time, and a screenshot should show it drawn."""
    page.evaluate(
        """(n) => new Promise((done) => {
            const next = () => (--n <= 0 ? done() : requestAnimationFrame(next));
            requestAnimationFrame(next);
        })""",
        frames,
    )


def _scrub_to(page: Any, k: int) -> None:
    """Move the review's step slider to ``k`` with the keyboard."""
    slider = page.locator("[role=slider]").first
    slider.focus()
    slider.press("Home")
    for _ in range(k):
        slider.press("ArrowRight")


def test_upload_shows_errors_by_element_then_the_design(
    server: LiveApp, page: Any, shots: Path
) -> None:
    page.goto(server.url + "/upload")
    # Element b points at a mesh the bundle does not hold.
    broken = zip_bundle(
        {"a": box((1, 1, 1), (0, 0, 0.5)), "b": box((1, 1, 1), (1, 0, 0.5))},
        paths={"b": "meshes/gone.obj"},
    )
    _drop(page, "broken.zip", broken)
    page.locator("#problem").wait_for()
    assert page.locator("#problem").get_attribute("data-code") == "mesh-missing"
    row = page.locator('tr[data-element="b"]')
    assert "not in the bundle" in row.locator("[data-role=message]").inner_text()
    assert page.locator('tr[data-element="a"] [data-role=message]').inner_text() == ""
    page.screenshot(path=str(shots / "upload-error.png"))

    _drop(page, "arch-15.zip", (SAMPLES / "arch-15.zip").read_bytes())
    page.locator("#design").wait_for()
    assert page.locator("#elements tbody tr").count() == 15
    card = page.locator("#design").inner_text().lower()
    assert "elements\n15" in card
    wait_for(lambda: page.evaluate("document.getElementById('preview').naturalWidth") > 0, 30)
    page.screenshot(path=str(shots / "upload-preview.png"), full_page=True)


@pytest.mark.slow  # a plan watched in the browser: 30 s
def test_plan_from_the_list_watch_progress_read_the_plan_review_it(
    server: LiveApp, arch: int, arch_statics: int, page: Any, shots: Path
) -> None:
    page.goto(server.url + "/")
    page.locator(f'tr[data-design="{arch}"] button', has_text="Plan…").click()
    form = page.locator(f'form[data-design="{arch}"]')
    form.locator("input[name=paths]").uncheck()
    form.locator("button[type=submit]").click()
    page.wait_for_url(re.compile(r"/jobs/\d+$"))
    job = int(page.url.rsplit("/", 1)[1])

    # Progress arrives from the event stream while the job runs.
    seen: set[str] = set()

    def succeeded() -> bool:
        seen.add(page.locator("[data-role=placed]").inner_text())
        badge = page.locator("[data-role=status] .badge")
        return badge.get_attribute("data-status") == "succeeded"

    wait_for(succeeded, 120, interval=0.2)
    assert page.locator("[data-role=placed]").inner_text() == "15 / 15"
    assert len(seen - {"0 / 15", "15 / 15"}) >= 1, seen
    assert int(page.locator("#chart").get_attribute("data-bars") or 0) >= 15
    assert page.locator('#log [data-type="subgoal_solved"]').count() == 15
    page.screenshot(path=str(shots / "job.png"), full_page=True)

    page.goto(f"{server.url}/plans/{job}")
    page.locator("#steps-table").wait_for()
    assert page.locator("[data-role=parts]").inner_text() == "15 / 15"
    assert page.locator("#steps-table tbody tr").count() == 15
    assert page.locator("#table3 tbody td").first.inner_text() == "neighbors"
    page.screenshot(path=str(shots / "plan.png"), full_page=True)

    page.get_by_text("Open the 3D review").click()
    page.wait_for_url(re.compile(rf"/viser/jobs/{job}/$"))
    page.get_by_text("15 elements · 15 steps").wait_for()
    assert _placed(page) == (15, 15)
    _drawn(page)
    page.screenshot(path=str(shots / "review-done.png"))
    _scrub_to(page, 3)
    wait_for(lambda: _placed(page) == (3, 15), 20)
    assert page.get_by_text(re.compile(r"step 4 · element")).count() >= 1
    _drawn(page)
    page.screenshot(path=str(shots / "review-step3.png"))
    page.get_by_role("button", name="Play").click()
    wait_for(lambda: _placed(page)[0] >= 5, 30)
    page.get_by_role("button", name="Pause").click()
    page.screenshot(path=str(shots / "review-playing.png"))


@pytest.mark.slow  # the wall planned with paths, three tabs: 55 s
def test_live_review_grows_and_two_reviewers_compare_side_by_side(
    server: LiveApp, arch: int, arch_statics: int, browser: Any, page: Any, shots: Path
) -> None:
    wall = _upload(server, SAMPLES / "wall-40.zip")
    # With paths, each subgoal takes seconds on any machine (without, a fast one plans the wall
    # before the page has connected). The job is cancelled once the page has shown the
    # structure at three sizes (on a loaded machine that takes longer than on an idle one);
    # the time limit ends it if that never happens.
    job = _start(server, wall, paths=True, time_limit_s=240)
    page.goto(f"{server.url}/viser/jobs/{job}/")
    page.get_by_text(re.compile(r"40 elements · \d+ steps")).wait_for()
    counts: set[int] = set()
    done: dict[str, bool] = {"shot": False, "cancelled": False}

    def finished() -> bool:
        k = _placed(page)[0]
        counts.add(k)
        if not done["shot"] and k >= 4:
            page.screenshot(path=str(shots / "review-live.png"))
            done["shot"] = True
        # Three sizes with parts in them: the first reading may be the empty structure.
        if len(counts - {0}) >= 3 and not done["cancelled"]:
            with server.client() as c:
                assert c.post(f"/api/jobs/{job}/cancel").status_code in (200, 202, 409)
            done["cancelled"] = True
        return bool(page.get_by_text(re.compile(r"^(complete|partial|failed|cancelled)")).count())

    wait_for(finished, 300, interval=0.3)
    with server.client() as c:
        assert wait_job(c, job)["status"] in ("succeeded", "failed", "cancelled")
        placed = int(c.get(f"/api/jobs/{job}/plan/steps", params={"limit": 1}).json()["count"])
    assert placed >= 3
    wait_for(lambda: _placed(page)[0] == placed, 20)
    # The structure grew in the browser: several counts were shown on the way.
    assert len(counts) >= 3, counts
    page.screenshot(path=str(shots / "review-live-done.png"))

    # Two plans of the arch side by side, in two reviewers' tabs with their own timelines.
    a, b = _neighbors_plan(server, arch), arch_statics
    with server.client() as c:
        assert wait_job(c, b)["status"] == "succeeded"
    other = browser.new_context(viewport={"width": 1280, "height": 860}).new_page()
    try:
        for tab in (page, other):
            tab.goto(f"{server.url}/viser/?job={a}&compare={b}")
            tab.get_by_text(re.compile(r"^B: arch-15")).first.wait_for(timeout=60_000)
        assert page.get_by_text(re.compile(r"ψ statics")).count() >= 1
        _scrub_to(page, 4)
        wait_for(lambda: "A: Placed 4 / 15" in page.inner_text("body"), 20)
        assert "B: Placed 4 / 15" in page.inner_text("body")
        assert "A: Placed 15 / 15" in other.inner_text("body")
        _drawn(page)
        page.screenshot(path=str(shots / "review-compare.png"))
    finally:
        other.context.close()
