"""The 3D review end to end without a browser: the websocket proxy, the hub, the sessions.

A real uvicorn serves the app with the backend tests' stand-in engine (fast steps, a crane
trajectory and no holds); websocket clients stand in for viser's page. Each connection gets
a session of its own, built from what the API says.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

import pytest
from frontend_helpers import (
    STANDIN,
    STANDIN_DIR,
    FakeViewer,
    LiveApp,
    settings_for,
    wait_for,
    wait_job,
    zip_bundle,
)
from helpers import box

from frontend.review import SESSION_PREFIX, ReviewHub, ReviewSession, connection_path
from frontend.web import frontend_state

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveApp]:
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(STANDIN_DIR), old) if p)
    tmp = tmp_path_factory.mktemp("review")
    try:
        with LiveApp(settings_for(tmp, engine=STANDIN)) as live:
            yield live
    finally:
        if old is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = old


def _design(app: LiveApp, name: str, ids: list[str]) -> int:
    meshes = {e: box((1.0, 0.4, 0.5), (1.0 * i, 0.0, 0.25)) for i, e in enumerate(ids)}
    with app.client() as c:
        r = c.post("/api/designs", files={"file": (f"{name}.zip", zip_bundle(meshes, name))})
        assert r.status_code == 201, r.text
        return int(r.json()["id"])


def _job(app: LiveApp, design: int, wait: bool = True, **params: Any) -> int:
    with app.client() as c:
        r = c.post("/api/jobs", json={"design_id": design, "params": params})
        assert r.status_code == 201, r.text
        job = int(r.json()["id"])
        if wait:
            assert wait_job(c, job)["status"] == "succeeded"
        return job


def _hub(app: LiveApp) -> ReviewHub:
    hub: ReviewHub = frontend_state(app.app).hub()
    return hub


def _connect(app: LiveApp, path: str) -> tuple[FakeViewer, ReviewSession]:
    before = {id(s) for s in _hub(app).sessions()}
    ws = FakeViewer(f"ws://127.0.0.1:{app.port}{path}")
    session: ReviewSession = wait_for(
        lambda: next((s for s in _hub(app).sessions() if id(s) not in before), None), 30
    )
    return ws, session


def _open(app: LiveApp, path: str) -> tuple[FakeViewer, ReviewSession]:
    ws, session = _connect(app, path)
    wait_for(lambda: "stepinfo" in session._gui, 60)
    return ws, session


def _text(session: ReviewSession, name: str) -> str:
    return str(session._gui[name].content)


def test_a_review_shows_the_plan_and_scrubs(app: LiveApp) -> None:
    design = _design(app, "trio", ["a", "b", "c"])
    job = _job(app, design)
    ws, session = _open(app, f"/viser/jobs/{job}/")
    try:
        assert session.n == 3 and session.k == 3
        assert "**Placed 3 / 3**" in _text(session, "position")
        assert "3 elements · 3 steps" in _text(session, "title")
        session._nudge(-2)
        assert session.k == 1
        assert "**Placed 1 / 3**" in _text(session, "position")
        assert "step 2" in _text(session, "stepinfo")
        frame = session.frames()[0]
        assert len(frame.placed) == 1
        first = session.plans[0].steps[0].element
        session._select(0, first)
        assert "step 1" in _text(session, "selected") and "(placed)" in _text(session, "selected")
        session._select(0, session.plans[0].steps[2].element)
        session._goto_selected()
        assert session.k == 2
        # The connection reached viser on the path the proxy registered.
        client_id = next(c for c, s in _hub(app)._sessions.items() if s is session)
        path = connection_path(_hub(app).server, client_id)
        assert path is not None and path.startswith(SESSION_PREFIX)
    finally:
        ws.close()
    wait_for(lambda: session.closed, 10)


def test_each_reviewer_has_a_timeline_of_their_own(app: LiveApp) -> None:
    design = _design(app, "pair", ["p", "q"])
    job = _job(app, design)
    ws1, s1 = _open(app, f"/viser/jobs/{job}/")
    ws2, s2 = _open(app, f"/viser/jobs/{job}")
    try:
        s1._nudge(-2)
        assert (s1.k, s2.k) == (0, 2)
        assert s1.client.client_id != s2.client.client_id
    finally:
        ws1.close()
        ws2.close()


def test_two_plans_side_by_side_share_the_timeline(app: LiveApp) -> None:
    design = _design(app, "duo", ["x", "y", "z"])
    a = _job(app, design, n_max=1)
    b = _job(app, design, n_max=2)
    ws, session = _open(app, f"/viser/jobs/{a},{b}/")
    try:
        assert len(session.plans) == 2 and session.n == 3
        assert [p.job_id for p in session.plans] == [a, b]
        assert "A: duo" in _text(session, "title") and "B: duo" in _text(session, "title")
        session._nudge(-1)
        frames = session.frames()
        assert [len(f.placed) for f in frames] == [2, 2]
        assert "A: " in _text(session, "stepinfo") and "B: " in _text(session, "stepinfo")
    finally:
        ws.close()


def test_a_running_job_grows_in_the_review(app: LiveApp) -> None:
    ids = [f"slow{i}" for i in range(8)]
    design = _design(app, "slow", ids)
    job = _job(app, design, wait=False)
    ws, session = _open(app, f"/viser/jobs/{job}/")
    try:
        plan = session.plans[0]
        start = plan.timeline.n
        assert start < len(ids)
        wait_for(lambda: plan.timeline.n > start, 30)
        wait_for(lambda: plan.live.final, 60)
        wait_for(lambda: plan.timeline.n == len(ids), 10)
        # It followed the planner: the timeline stands at the end.
        wait_for(lambda: session.k == len(ids), 10)
        assert "succeeded" in _text(session, "live")
    finally:
        ws.close()


def test_a_job_that_is_not_yours_is_refused_in_the_panel(app: LiveApp) -> None:
    ws, session = _connect(app, "/viser/jobs/999999/")
    try:
        wait_for(lambda: not any(t.is_alive() for t in session._threads), 30)
        assert session.plans == [] and session._gui == {}
    finally:
        ws.close()
