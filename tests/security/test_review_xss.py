"""Findings 1–3 and 8: the 3D review runs no script from a link, a design name or an element id,
and connects to no websocket but its own.

Each test opens the review in Chromium and asserts that no dialog opened (the payloads call
``alert``) and that every websocket the page made went to this server.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from typing import Any

import pytest
from frontend_helpers import LiveApp, PlanWriter, make_step, settings_for, zip_bundle
from helpers import box

pytestmark = pytest.mark.slow

#: viser's markdown keeps raw HTML; React drops ``onerror`` strings, but an iframe's srcdoc
#: runs in Montage's origin.
NAME = "<iframe srcdoc=\"<script>alert('name')</script>\"></iframe> wall"
#: A backtick closes a naive code span; a blank line ends the paragraph around it.
IDS = [
    "a`<iframe srcdoc=\"<script>alert('id')</script>\"></iframe>`",
    "b\n\n<iframe srcdoc=\"<script>alert('line')</script>\"></iframe>",
    "c",
]


class HostileSocket:
    """A websocket server on another loopback port that records who connects."""

    def __init__(self) -> None:
        from websockets.sync.server import serve

        self.connections: list[str] = []
        self.server = serve(self._handle, "127.0.0.1", 0)
        self.port = self.server.socket.getsockname()[1]
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def _handle(self, ws: Any) -> None:
        self.connections.append(ws.request.path)
        ws.close()

    def close(self) -> None:
        self.server.shutdown()


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveApp]:
    with LiveApp(settings_for(tmp_path_factory.mktemp("xss"), executor="none")) as live:
        yield live


@pytest.fixture(scope="module")
def hostile_job(app: LiveApp) -> int:
    """A design with a hostile name and ids, and a job whose plan places them (one needs
    support, so the support list shows its id too). The design is stored through the service,
    as one stored before any check of the upload would be."""
    from backend.schemas.designs import DesignOptions

    meshes = {eid: box((0.3, 0.3, 0.3), (0.0, 0.0, 0.15 + 0.3 * i)) for i, eid in enumerate(IDS)}
    state = app.app.state.montage
    design = state.designs.upload(
        state.local_account_id, zip_bundle(meshes, name=NAME), "hostile.zip", DesignOptions()
    )
    with app.client() as c:
        r = c.post("/api/jobs", json={"design_id": design.id, "params": {"paths": False}})
        assert r.status_code == 201, r.text
        job = int(r.json()["id"])
    writer = PlanWriter(app, job)
    writer.solve(*(make_step(i, eid, needs_support=i == 0) for i, eid in enumerate(IDS)))
    writer.finish(len(IDS))
    return job


def _open(browser: Any, url: str) -> tuple[Any, Any, list[str], list[str]]:
    context = browser.new_context(viewport={"width": 1280, "height": 860})
    page = context.new_page()
    page.set_default_timeout(60_000)
    dialogs: list[str] = []
    sockets: list[str] = []

    def on_dialog(d: Any) -> None:
        dialogs.append(d.message)
        d.dismiss()

    page.on("dialog", on_dialog)
    page.on("websocket", lambda ws: sockets.append(ws.url))
    page.goto(url)
    return context, page, dialogs, sockets


def test_the_review_ignores_a_foreign_websocket_in_its_address(
    app: LiveApp, hostile_job: int, browser: Any
) -> None:
    hostile = HostileSocket()
    try:
        for param in ("websocket", "playbackPath"):
            target = f"ws://127.0.0.1:{hostile.port}/x"
            url = f"{app.url}/viser/jobs/{hostile_job}/?{param}={target}"
            context, page, dialogs, sockets = _open(browser, url)
            try:
                page.wait_for_timeout(4000)
                assert hostile.connections == [], (param, hostile.connections)
                assert all(s.startswith(f"ws://127.0.0.1:{app.port}/") for s in sockets), sockets
                assert dialogs == []
            finally:
                context.close()
    finally:
        hostile.close()


def test_a_hostile_name_and_ids_show_as_text_and_run_nothing(
    app: LiveApp, hostile_job: int, browser: Any
) -> None:
    context, page, dialogs, sockets = _open(browser, f"{app.url}/viser/jobs/{hostile_job}/")
    try:
        # The review has loaded when its position line is there; the payloads show as text.
        page.get_by_text("Placed", exact=False).first.wait_for()
        page.wait_for_timeout(2000)
        body = page.inner_text("body")
        assert "<script>alert('name')</script>\"></iframe> wall" in body, body[:1000]
        # Back to the first steps: "Current step" shows their ids, the first its support list.
        back = page.get_by_text("◀ Step back")
        back.click()  # at the end and one step back, the last step shows
        for payload in ("alert('line')", "alert('id')"):
            back.click()
            page.get_by_text(payload, exact=False).first.wait_for()
        page.wait_for_timeout(1000)
        assert dialogs == []
        assert page.locator("iframe").count() == 0
        assert sockets and all(s.startswith(f"ws://127.0.0.1:{app.port}/") for s in sockets)
    finally:
        context.close()


def test_the_review_websocket_refuses_another_origin(app: LiveApp, hostile_job: int) -> None:
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    url = f"ws://127.0.0.1:{app.port}/viser/jobs/{hostile_job}/"
    with pytest.raises(InvalidStatus):
        connect(url, origin="http://evil.example", subprotocols=["viser-v1.1.1"]).close()  # type: ignore[list-item,arg-type]
    # The review's own page may.
    ws = connect(url, origin=app.url, subprotocols=["viser-v1.1.1"])  # type: ignore[list-item,arg-type]
    ws.close()
