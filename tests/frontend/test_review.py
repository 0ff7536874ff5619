"""The 3D review end to end without a browser: the websocket proxy, the hub, the sessions.

A real uvicorn serves the app with no workers; the test stores each job's steps and events
through the service's job queue, as a worker would, at its own pace (so the live review is
tested without racing a planner). A websocket client stands in for viser's page. Each
connection gets a session of its own, built from what the API says.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from frontend_helpers import (
    FakeViewer,
    LiveApp,
    PlanWriter,
    make_step,
    settings_for,
    wait_for,
    zip_bundle,
)
from helpers import box

from frontend.review import SESSION_PREFIX, ReviewHub, ReviewSession, connection_path
from frontend.web import frontend_state
from planner import load_design
from planner.robots.fleet import load_fleet


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveApp]:
    tmp = tmp_path_factory.mktemp("review")
    with LiveApp(settings_for(tmp, executor="none")) as live:
        yield live


class Stored:
    """A design stored over the API, and a job of it whose plan the test writes."""

    def __init__(self, app: LiveApp, ids: list[str], name: str = "row") -> None:
        meshes = {e: box((1.0, 0.4, 0.5), (1.0 * i, 0.0, 0.25)) for i, e in enumerate(ids)}
        data = zip_bundle(meshes, name)
        self.ids = ids
        self.home = load_fleet(load_design(data, filename="row.zip")).home()
        with app.client() as c:
            r = c.post("/api/designs", files={"file": (f"{name}.zip", data)})
            assert r.status_code == 201, r.text
            self.design = int(r.json()["id"])
        self.app = app

    def job(self, **params: object) -> tuple[int, PlanWriter]:
        with self.app.client() as c:
            r = c.post("/api/jobs", json={"design_id": self.design, "params": params})
            assert r.status_code == 201, r.text
        job = int(r.json()["id"])
        return job, PlanWriter(self.app, job)

    def step(self, order: int, element: str) -> object:
        return make_step(order, element, base=self.home)

    def planned(self, order: list[str] | None = None, **params: object) -> int:
        job, writer = self.job(**params)
        for i, e in enumerate(order or self.ids):
            writer.solve(self.step(i, e))  # type: ignore[arg-type]
        writer.finish(len(self.ids))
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
    wait_for(session.ready.is_set, 60)
    return ws, session


def _text(session: ReviewSession, name: str) -> str:
    return str(session._gui[name].content)


def test_a_review_shows_the_plan_and_scrubs(app: LiveApp) -> None:
    stored = Stored(app, ["a", "b", "c"], "trio")
    job = stored.planned(["b", "a", "c"])
    ws, session = _open(app, f"/viser/jobs/{job}/")
    try:
        assert session.n == 3 and session.k == 3
        assert "**Placed 3 / 3**" in _text(session, "position")
        assert "3 elements · 3 steps" in _text(session, "title")
        session._nudge(-2)
        assert session.k == 1
        assert "**Placed 1 / 3**" in _text(session, "position")
        assert "step 2" in _text(session, "stepinfo") and "`a`" in _text(session, "stepinfo")
        frame = session.frames()[0]
        assert frame.placed == {"b"} and frame.moving is not None
        assert frame.moving.element == "a"
        # Playback moves the robots: the crane is where its trajectory says.
        session.u = 0.5
        crane = session.frames()[0].configurations["crane"]
        assert np.allclose(crane, stored.home["crane"] + 0.1)
        session._select(0, "b")
        assert "step 1" in _text(session, "selected") and "(placed)" in _text(session, "selected")
        session._select(0, "c")
        session._goto_selected()
        assert session.k == 2
        # A close look at the part of the step: where it waits, at the stock.
        session._look_at_step()
        frame = session.frames()[0]
        assert frame.moving is not None
        stock = frame.moving.T_world_element[:3, 3]
        look = np.asarray(session.client.camera.look_at)
        assert np.linalg.norm(look[:2] - stock[:2]) < 5.0
        # The connection reached viser on the path the proxy registered.
        client_id = next(c for c, s in _hub(app)._sessions.items() if s is session)
        path = connection_path(_hub(app).server, client_id)
        assert path is not None and path.startswith(SESSION_PREFIX)
    finally:
        ws.close()
    wait_for(lambda: session.closed, 10)


def test_each_reviewer_has_a_timeline_of_their_own(app: LiveApp) -> None:
    job = Stored(app, ["p", "q"], "pair").planned()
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
    stored = Stored(app, ["x", "y", "z"], "duo")
    a = stored.planned(["x", "y", "z"])
    b = stored.planned(["z", "y", "x"], stability="statics")
    ws, session = _open(app, f"/viser/jobs/{a},{b}/")
    try:
        assert len(session.plans) == 2 and session.n == 3
        assert [p.job_id for p in session.plans] == [a, b]
        title = _text(session, "title")
        assert "A: duo" in title and "B: duo" in title and "ψ statics" in title
        session._nudge(-2)
        placed = [f.placed for f in session.frames()]
        assert placed == [{"x"}, {"z"}]
        assert "A: **Placed 1 / 3**" in _text(session, "position")
        assert "B: **Placed 1 / 3**" in _text(session, "position")
        # The same part, clicked: its step in each plan.
        session._select(1, "x")
        assert "A: step 1" in _text(session, "selected")
        assert "B: step 3" in _text(session, "selected")
    finally:
        ws.close()


def test_a_running_job_grows_in_the_review(app: LiveApp) -> None:
    stored = Stored(app, ["r0", "r1", "r2", "r3"], "growing")
    job, writer = stored.job()
    writer.solve(stored.step(0, "r0"))  # type: ignore[arg-type]
    ws, session = _open(app, f"/viser/jobs/{job}/")
    try:
        plan = session.plans[0]
        assert plan.timeline.n == 1
        wait_for(lambda: session.k == 1, 20)  # the timeline follows the planner asynchronously
        assert "running" in _text(session, "live") and "current n_h = 1" in _text(session, "live")
        # The candidates: parts on the ground next to the placed one.
        assert "candidate parts" in _text(session, "live")
        writer.solve(stored.step(1, "r1"), stored.step(2, "r2"), n_h=2)
        wait_for(lambda: plan.timeline.n == 3, 20)
        # It followed the planner: the timeline stands at the end.
        wait_for(lambda: session.k == 3, 10)
        wait_for(lambda: "current n_h = 2" in _text(session, "live"), 10)
        # A reviewer who scrubs back stays where they are when more arrives.
        session._gui["follow"].value = False
        wait_for(lambda: not session.follow, 10)
        session._nudge(-2)
        writer.solve(stored.step(3, "r3"))
        wait_for(lambda: plan.timeline.n == 4, 20)
        assert session.k == 1
        writer.finish(4)
        wait_for(lambda: plan.live.final, 20)
        # Ended, it reads the outcome in the API's words, not the job's state.
        wait_for(lambda: "complete — 4 of 4 placed" in _text(session, "live"), 10)
        assert "succeeded" not in _text(session, "live")
    finally:
        ws.close()


def test_a_job_that_is_not_yours_is_refused_in_the_panel(app: LiveApp) -> None:
    ws, session = _connect(app, "/viser/jobs/999999/")
    try:
        wait_for(lambda: not any(t.is_alive() for t in session._threads), 30)
        assert session.plans == [] and session._gui == {}
    finally:
        ws.close()


def test_a_design_alone_in_3d(app: LiveApp) -> None:
    stored = Stored(app, ["d0", "d1"], "alone")
    ws, session = _open(app, f"/viser/designs/{stored.design}/")
    try:
        assert "design only" in _text(session, "title")
        assert session.frames()[0].placed == {"d0", "d1"}
    finally:
        ws.close()


def test_a_partial_plan_says_so_and_a_part_not_placed_says_why(app: LiveApp) -> None:
    from planner.plan import Failure

    stored = Stored(app, ["x", "y", "z"], "partial-row")
    job, writer = stored.job()
    writer.solve(stored.step(0, "x"))  # type: ignore[arg-type]
    writer.solve(stored.step(1, "y"))  # type: ignore[arg-type]
    reason = (
        "P_seq: placing element 'z': no solution within t_max = 5 s (117 attempts); last "
        "attempt: the NLP found no feasible point (IPOPT Infeasible_Problem_Detected; rows "
        "touch/pick/0 violated by 0.0129)"
    )
    writer.finish(3, [Failure(element="z", bound="seq", reason=reason)])
    ws, session = _open(app, f"/viser/jobs/{job}/")
    try:
        live = _text(session, "live")
        assert live.startswith("**partial — 2 of 3 placed**") and "succeeded" not in live
        session._select(0, "z")
        selected = _text(session, "selected")
        assert "z was not placed: the crane's hook cannot take z by one of its faces" in selected
        assert "**What you can change:**" in selected
        # the detail is escaped like all text from the planner (markdown: P\\_seq)
        assert "technical detail: P\\_seq" in selected.split("What you can change")[1]
    finally:
        ws.close()
