"""One reviewer's 3D review: their scene, panel, timeline and playback (per viser client).

Every reviewer (browser tab) gets a session of their own: the scene objects are added to that
client's scene only, the camera is the client's, and the timeline, colour mode and selection
live here, so several people review at once without moving each other's view.

A session reads everything over the API (:class:`frontend._api.MontageApi`): the jobs, their
designs, the stored steps. A job still running is followed live: a thread per job reads its
event stream, and each ``subgoal_solved`` makes the session fetch the new steps and grow the
structure (and move the timeline along when it was at the end, "follow").
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import logging
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import httpx
import numpy as np
from numpy.typing import NDArray

from frontend import _colours as C
from frontend import _text as T
from frontend._api import ApiProblemError, MontageApi
from frontend._designs import DesignCache
from frontend._live import LiveStatus, candidates
from frontend._markdown import md_text
from frontend._scene import PlanScene, element_looks, scene_bounds, side_by_side_offset
from frontend._timeline import Frame, Timeline, shared_length, step_seconds
from planner.design import Design
from planner.plan import PlanStep
from planner.robots.fleet import Fleet, load_fleet

log = logging.getLogger(__name__)

Array = NDArray[np.float64]

#: Playback speeds offered, as multiples of the plan's motion time.
SPEEDS = {"×10": 10.0, "×30": 30.0, "×100": 100.0, "×300": 300.0, "×1000": 1000.0}
DEFAULT_SPEED = "×30"
#: Frames per second of playback (software WebGL in a headless browser keeps up with this).
PLAY_FPS = 10.0
#: Shortest wall time of one step in playback, so that a motion is always seen.
MIN_STEP_WALL = 0.4
#: Seconds a live session waits before reading a closed event stream again.
RECONNECT_SECONDS = 1.0
COLOUR_MODES = {"order (Fig. 4)": "order", "ψ after the step": "psi"}
#: Where the camera starts: from the front left, above the scene ...
VIEW_DIRECTION = np.array([-0.35, -0.9, 0.6])
#: ... this many scene diagonals away ...
VIEW_DISTANCE = 0.75
#: ... looking at a point this many diagonals right of the centre (the panel covers the right).
PANEL_SHIFT = 0.1
#: "Look at this step": metres from the element, at least, and in element sizes.
CLOSE_UP_MIN = 6.0
CLOSE_UP_SPANS = 6.0


@dataclass(frozen=True)
class ReviewRequest:
    """What a reviewer asked for: one or two jobs (side by side), or a design alone.

    ``base_url`` is the API the session reads from, ``token`` the reviewer's credentials.
    """

    base_url: str
    token: str | None = None
    jobs: tuple[int, ...] = ()
    design: int | None = None


@dataclass
class PlanView:
    """One plan in a session: its design, robots, steps, timeline, live state and scene."""

    label: str
    short: str
    job_id: int | None
    design: Design
    fleet: Fleet
    timeline: Timeline
    steps: list[PlanStep]
    live: LiveStatus
    params: dict[str, Any] = field(default_factory=dict)
    scene: PlanScene | None = None

    def tool_pose(self, agent: str, q: Array) -> Array:
        """World pose (4, 4) of an agent's tool (for the carried element)."""
        return self.fleet.robot(agent).tool_pose(q)

    def step_of(self, element: str) -> PlanStep | None:
        """The step that places ``element`` (None when it is not planned)."""
        i = self.timeline.order_of().get(element)
        return self.steps[i] if i is not None else None

    @property
    def following_live(self) -> bool:
        """The job is still running."""
        return self.job_id is not None and not self.live.final


class ReviewSession:
    """The review of one viser client (start it with :meth:`start`, end with :meth:`close`)."""

    def __init__(self, client: Any, request: ReviewRequest, designs: DesignCache) -> None:
        self.client = client
        self.request = request
        self.designs = designs
        self.plans: list[PlanView] = []
        self.k = 0
        self.u = 0.0
        self.mode = "order"
        self.ghosts = True
        self.follow = True
        self.selected: str | None = None
        self.playing = False
        self.speed = SPEEDS[DEFAULT_SPEED]
        self._lock = threading.RLock()
        self._closed = threading.Event()
        self._wake = threading.Event()
        self.ready = threading.Event()
        """Set once the panel exists and shows the first position (tests wait for it)."""
        self._threads: list[threading.Thread] = []
        self._gui: dict[str, Any] = {}
        self._colours: list[dict[str, C.RGB]] = []

    # --- lifecycle -------------------------------------------------------------------------

    def start(self) -> None:
        """Build the review in a thread of its own (loading a design takes seconds)."""
        self._spawn(self._run, "review-session")

    def close(self) -> None:
        """Stop playback and the live streams (the client has gone)."""
        self._closed.set()
        self._wake.set()

    @property
    def closed(self) -> bool:
        """The session has ended."""
        return self._closed.is_set()

    def _spawn(self, target: Callable[..., None], name: str, *args: Any) -> None:
        t = threading.Thread(target=target, args=args, name=name, daemon=True)
        self._threads.append(t)
        t.start()

    def _run(self) -> None:
        status = self.client.gui.add_markdown("Loading the review…")
        api = MontageApi(self.request.base_url, self.request.token)
        try:
            self._load(api)
            status.remove()
            self._build()
            for i, plan in enumerate(self.plans):
                if plan.following_live:
                    self._spawn(self._follow, f"review-live-{plan.job_id}", i)
            self._play_loop()
        except ApiProblemError as exc:
            status.content = f"**Cannot open the review**: {md_text(exc.detail)} ({exc.status})"
        except Exception as exc:
            log.exception("review session failed")
            status.content = f"**The review failed**: {type(exc).__name__}: {md_text(exc)}"
        finally:
            api.close()

    # --- loading ---------------------------------------------------------------------------

    def _load(self, api: MontageApi) -> None:
        jobs = [api.job(j) for j in self.request.jobs]
        design_ids = [int(j["design_id"]) for j in jobs]
        if not jobs and self.request.design is not None:
            design_ids = [self.request.design]
        if not design_ids:
            raise ApiProblemError(404, "no job or design named")
        for i, design_id in enumerate(design_ids):
            doc = api.design(design_id)
            design = self.designs.get(doc, functools.partial(api.design_file, design_id))
            fleet = load_fleet(design)
            job = jobs[i] if i < len(jobs) else None
            steps = api.steps(int(job["id"])) if job is not None else []
            live = LiveStatus(
                status=str(job["status"]) if job else "design", total=len(design.elements)
            )
            if job is not None:
                progress = job.get("progress") or {}
                live.placed = len(steps)
                live.subgoal = progress.get("subgoal")
                live.n_h = progress.get("n_h")
                if live.final:
                    _ended(live, job, api.plan_header(int(job["id"])))
            label = _label(job, doc, i, len(design_ids))
            timeline = Timeline(fleet.home(), steps)
            self.plans.append(
                PlanView(
                    label,
                    "AB"[i] if len(design_ids) > 1 else "",
                    int(job["id"]) if job else None,
                    design,
                    fleet,
                    timeline,
                    list(steps),
                    live,
                    dict(job.get("params") or {}) if job else {},
                )
            )

    # --- building the scene and the panel -----------------------------------------------------

    def _build(self) -> None:
        client = self.client
        client.scene.set_up_direction("+z")
        bounds = [scene_bounds(p.design, p.fleet) for p in self.plans]
        offsets = [np.zeros(3)]
        for b_prev, b in itertools.pairwise(bounds):
            shifted = b_prev + offsets[-1]
            offsets.append(side_by_side_offset(shifted, b))
        lo = np.min([b[0] + o for b, o in zip(bounds, offsets, strict=True)], axis=0)
        hi = np.max([b[1] + o for b, o in zip(bounds, offsets, strict=True)], axis=0)
        size = float(np.linalg.norm(hi - lo))
        centre = (lo + hi) / 2
        client.scene.add_grid(
            "/ground",
            width=float(hi[0] - lo[0]) + 10,
            height=float(hi[1] - lo[1]) + 10,
            cell_size=1.0,
            section_size=5.0,
            # An opaque ground hides what the robot files put under it (the mobile's mast).
            plane_color=(238, 240, 236),
            plane_opacity=1.0,
            position=(float(centre[0]), float(centre[1]), float(lo[2]) - 0.005),
        )
        compare = len(self.plans) > 1
        for i, (plan, offset) in enumerate(zip(self.plans, offsets, strict=True)):
            plan.scene = PlanScene(
                client.scene,
                f"/plan{i}",
                plan.design,
                plan.fleet,
                offset,
                functools.partial(self._select, i),
                title=plan.label if compare else None,
            )
        client.camera.up_direction = (0.0, 0.0, 1.0)
        # From the front left, above; the target is shifted right so that the scene sits left
        # of the panel. viser moves look_at along with position: set the position first.
        view = VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION)
        right = np.cross(-view, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        target = centre + PANEL_SHIFT * size * right
        client.camera.position = tuple(target + VIEW_DISTANCE * size * view)
        client.camera.look_at = tuple(target)
        # The colours and the position (the whole plan, as the step slider starts) exist before
        # the panel does: its callbacks may render at once, and a reviewer who sees the panel
        # sees the session's state.
        self._recolour()
        self.k, self.u = self.n, 0.0
        self._build_panel()
        self._render()
        self.ready.set()

    def _build_panel(self) -> None:
        gui = self.client.gui
        g = self._gui
        g["title"] = gui.add_markdown(self._title())
        g["live"] = gui.add_markdown("", visible=any(p.job_id for p in self.plans))
        g["position"] = gui.add_markdown("")
        with gui.add_folder("Timeline"):
            n = self.n
            g["step"] = gui.add_slider(
                "Step", min=0, max=max(n, 1), step=1, initial_value=n, disabled=n == 0
            )
            g["motion"] = gui.add_slider("Motion %", min=0, max=100, step=1, initial_value=0)
            g["play"] = gui.add_button("Play", icon=None)
            g["prev"] = gui.add_button("◀ Step back")
            g["next"] = gui.add_button("Step forward ▶")
            g["speed"] = gui.add_dropdown("Speed", tuple(SPEEDS), initial_value=DEFAULT_SPEED)
        with gui.add_folder("View"):
            g["colour"] = gui.add_dropdown("Colour by", tuple(COLOUR_MODES))
            g["ghosts"] = gui.add_checkbox("Show unplaced parts", initial_value=True)
            if any(p.following_live for p in self.plans):
                g["follow"] = gui.add_checkbox("Follow the planner", initial_value=True)
            g["legend"] = gui.add_markdown(T.legend_text(self.mode))
        with gui.add_folder("Current step"):
            g["stepinfo"] = gui.add_markdown("")
            g["look"] = gui.add_button("Look at this step")
        with gui.add_folder("Selected part"):
            g["selected"] = gui.add_markdown("Click a part to see its step.")
            g["goto"] = gui.add_button("Go to its step", visible=False)
        g["links"] = gui.add_markdown(self._links())

        g["step"].on_update(lambda _e: self._on_step())
        g["motion"].on_update(lambda _e: self._on_motion())
        g["play"].on_click(lambda _e: self._toggle_play())
        g["prev"].on_click(lambda _e: self._nudge(-1))
        g["next"].on_click(lambda _e: self._nudge(+1))
        g["speed"].on_update(lambda _e: self._on_speed())
        g["colour"].on_update(lambda _e: self._on_colour())
        g["ghosts"].on_update(lambda _e: self._on_ghosts())
        if "follow" in g:
            g["follow"].on_update(lambda _e: self._on_follow())
        g["goto"].on_click(lambda _e: self._goto_selected())
        g["look"].on_click(lambda _e: self._look_at_step())

    def _title(self) -> str:
        if not any(p.job_id for p in self.plans):
            p = self.plans[0]
            return f"**{md_text(p.label)}** · {len(p.design.elements)} elements · design only"
        heads = [
            f"**{md_text(p.label)}** · {len(p.design.elements)} elements · {p.timeline.n} steps"
            for p in self.plans
        ]
        return "  \n".join(heads)

    def _links(self) -> str:
        links = []
        for p in self.plans:
            if p.job_id is not None:
                links.append(f"[job {p.job_id}](/jobs/{p.job_id}) · [plan](/plans/{p.job_id})")
        return " · ".join(links) if links else "[designs and jobs](/)"

    @property
    def n(self) -> int:
        """Steps of the shared timeline."""
        return shared_length([p.timeline for p in self.plans])

    # --- GUI callbacks (viser's thread pool) --------------------------------------------------

    def _on_step(self) -> None:
        k = int(self._gui["step"].value)
        with self._lock:
            if k == self.k:
                return
            self.k, self.u = k, 0.0
            self.follow = self.follow and k >= self.n
        self._render(sync_sliders=True)

    def _on_motion(self) -> None:
        u = float(self._gui["motion"].value) / 100.0
        with self._lock:
            if abs(u - self.u) < 0.005 or self.k >= self.n:
                return
            self.u = u
        self._render()

    def _toggle_play(self) -> None:
        with self._lock:
            self.playing = not self.playing
            if self.playing and self.k >= self.n:
                self.k, self.u = 0, 0.0
        self._gui["play"].label = "Pause" if self.playing else "Play"
        self._wake.set()
        self._render(sync_sliders=True)

    def _nudge(self, by: int) -> None:
        with self._lock:
            self.k, self.u = int(min(max(self.k + by, 0), self.n)), 0.0
        self._render(sync_sliders=True)

    def _on_speed(self) -> None:
        self.speed = SPEEDS.get(str(self._gui["speed"].value), SPEEDS[DEFAULT_SPEED])

    def _on_colour(self) -> None:
        self.mode = COLOUR_MODES.get(str(self._gui["colour"].value), "order")
        self._gui["legend"].content = T.legend_text(self.mode)
        self._recolour()
        self._render()

    def _on_ghosts(self) -> None:
        self.ghosts = bool(self._gui["ghosts"].value)
        self._render()

    def _on_follow(self) -> None:
        self.follow = bool(self._gui["follow"].value)
        if self.follow:
            with self._lock:
                self.k, self.u = self.n, 0.0
            self._render(sync_sliders=True)

    def _select(self, plan: int, element: str) -> None:
        with self._lock:
            self.selected = element
        texts = []
        compare = len(self.plans) > 1
        for p in self.plans:
            step = p.step_of(element)
            texts.append(
                T.element_text(
                    element,
                    step,
                    self.k,
                    p.live.set_aside.get(element),
                    p.short if compare else None,
                )
            )
        self._gui["selected"].content = "\n\n".join(texts)
        self._gui["goto"].visible = self.plans[plan].step_of(element) is not None
        self._goto_plan = plan
        self._render()

    def _goto_selected(self) -> None:
        plan = getattr(self, "_goto_plan", 0)
        step = self.plans[plan].step_of(self.selected) if self.selected else None
        if step is None:
            return
        with self._lock:
            self.k, self.u = step.order, 0.0
        self._render(sync_sliders=True)

    def _look_at_step(self) -> None:
        """Move this reviewer's camera close to the current step's element (first plan)."""
        p = self.plans[0]
        if p.timeline.n == 0 or p.scene is None:
            return
        with self._lock:
            k = min(self.k, p.timeline.n - 1)
        frame = self.frames()[0]
        element = p.design.element(p.timeline.motions[k].element)
        centre = element.aabb_world.mean(axis=0)
        if frame.moving is not None and frame.moving.element == element.id:
            # Where it is now (carried, or waiting at the stock), not where it will be.
            T = frame.moving.T_world_element @ np.linalg.inv(element.T_world_element)
            centre = T[:3, :3] @ centre + T[:3, 3]
        span = float(np.linalg.norm(element.aabb_world[1] - element.aabb_world[0]))
        distance = max(CLOSE_UP_MIN, CLOSE_UP_SPANS * span)
        view = VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION)
        right = np.cross(-view, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        target = centre + p.scene.offset + PANEL_SHIFT * 2 * distance * right
        self.client.camera.position = tuple(target + distance * view)
        self.client.camera.look_at = tuple(target)

    # --- drawing -------------------------------------------------------------------------------

    def _recolour(self) -> None:
        colours = []
        for p in self.plans:
            if self.mode == "psi":
                colours.append(
                    C.psi_colours(
                        {s.element: s.psi for s in p.steps},
                        {s.element: s.needs_support for s in p.steps},
                    )
                )
            elif p.job_id is None:
                # No order yet: low parts dark, high parts light.
                by_height = sorted(p.design.elements, key=lambda e: float(e.com_world[2]))
                colours.append(C.order_colours({e.id: i for i, e in enumerate(by_height)}))
            else:
                total = len(p.design.elements) if p.following_live else None
                colours.append(C.order_colours(p.timeline.order_of(), total))
        self._colours = colours

    def frames(self) -> list[Frame]:
        """The frame of every plan at the session's point of the timeline."""
        with self._lock:
            k, u = self.k, self.u
        out = []
        for p in self.plans:
            frame = p.timeline.frame(k, u, p.tool_pose)
            if p.job_id is None:
                # A design without a plan stands complete.
                frame = dataclasses.replace(
                    frame, placed=frozenset(e.id for e in p.design.elements)
                )
            out.append(frame)
        return out

    def _render(self, sync_sliders: bool = False) -> None:
        if self.closed or not self._gui:
            return
        with self._lock:
            k, u = self.k, self.u
            frames = self.frames()
            with self.client.atomic():
                for p, frame, colours in zip(self.plans, frames, self._colours, strict=True):
                    live_end = p.following_live and frame.k >= p.timeline.n
                    cands: Sequence[str] = ()
                    if live_end:
                        cands = p.live.attempting or candidates(
                            p.design.neighbors,
                            set(p.design.supports),
                            frame.placed,
                            p.live.set_aside,
                        )
                    # The parts set aside are marked once the timeline has reached the point
                    # where the planner gave up on them (its end); before that they are ghosts.
                    aside = p.live.set_aside if frame.k >= p.timeline.n else {}
                    looks = element_looks(
                        [e.id for e in p.design.elements],
                        frame,
                        colours,
                        ghosts=self.ghosts,
                        candidates=cands,
                        set_aside=aside,
                        selected=self.selected,
                    )
                    assert p.scene is not None
                    p.scene.show(frame, looks)
                self._gui["position"].content = self._position_text(k, u)
                self._gui["stepinfo"].content = self._step_text(k)
                self._gui["live"].content = self._live_text()
                if sync_sliders:
                    self._sync_sliders(k, u)

    def _sync_sliders(self, k: int, u: float) -> None:
        n = self.n
        step = self._gui["step"]
        if step.max != max(n, 1):
            step.max = max(n, 1)
        step.disabled = n == 0
        if int(step.value) != k:
            step.value = k
        motion = self._gui["motion"]
        if int(motion.value) != round(u * 100):
            motion.value = round(u * 100)

    def _position_text(self, k: int, u: float) -> str:
        if len(self.plans) == 1:
            p = self.plans[0]
            total = len(p.design.elements)
            return T.position_text(min(k, p.timeline.n), u, p.timeline.n, total)
        return "  \n".join(
            f"{md_text(p.short)}: " + T.position_text(min(k, p.timeline.n), u, p.timeline.n)
            for p in self.plans
        )

    def _step_text(self, k: int) -> str:
        compare = len(self.plans) > 1
        texts = []
        for p in self.plans:
            n = p.timeline.n
            if n == 0:
                texts.append(f"{md_text(p.label)}: no steps yet" if compare else "No steps yet.")
                continue
            step = p.steps[min(k, n - 1)]
            texts.append(T.step_text(step, p.short if compare else None))
        return "\n\n".join(texts)

    def _live_text(self) -> str:
        texts = []
        compare = len(self.plans) > 1
        for p in self.plans:
            if p.job_id is None:
                continue
            cands = 0
            if p.following_live and not p.live.attempting:
                placed = set(p.timeline.elements(p.timeline.n))
                cands = len(
                    candidates(p.design.neighbors, set(p.design.supports), placed, p.live.set_aside)
                )
            texts.append(T.live_text(p.live, p.short if compare else None, cands))
        return "  \n".join(texts)

    # --- playback ------------------------------------------------------------------------------

    def _play_loop(self) -> None:
        last = time.monotonic()
        while not self.closed:
            if not self.playing:
                self._wake.wait(1.0)
                self._wake.clear()
                last = time.monotonic()
                continue
            time.sleep(1.0 / PLAY_FPS)
            now = time.monotonic()
            dt, last = now - last, now
            with self._lock:
                n = self.n
                if self.k >= n:
                    live = any(p.following_live for p in self.plans)
                    if not live:
                        self.playing = False
                        self._gui["play"].label = "Play"
                    continue
                seconds = step_seconds([p.timeline for p in self.plans], self.k)
                wall = max(MIN_STEP_WALL, seconds / self.speed)
                self.u += dt / wall
                if self.u >= 1.0:
                    self.k, self.u = self.k + 1, 0.0
            self._render(sync_sliders=True)

    # --- live ----------------------------------------------------------------------------------

    def _follow(self, index: int) -> None:
        plan = self.plans[index]
        assert plan.job_id is not None
        api = MontageApi(self.request.base_url, self.request.token)
        try:
            while not self.closed and not plan.live.final:
                try:
                    for seq, kind, data in api.events(plan.job_id, plan.live.last_seq, 15.0):
                        if self.closed:
                            return
                        if plan.live.apply(seq, kind, data):
                            self._grow(index, api)
                        elif kind in ("subgoal_started", "horizon", "set_aside", "job_finished"):
                            self._render()
                except ApiProblemError as exc:
                    log.warning("review of job %s: %s", plan.job_id, exc.detail)
                    return
                except httpx.TransportError as exc:
                    # A read timeout on a quiet stream, or the server restarting: read again.
                    log.debug("review of job %s: stream ended (%s)", plan.job_id, exc)
                except Exception:
                    log.exception("review of job %s: live update failed", plan.job_id)
                if not plan.live.final:
                    self._closed.wait(RECONNECT_SECONDS)
            self._grow(index, api)
            if not self.closed:
                _ended(plan.live, api.job(plan.job_id), api.plan_header(plan.job_id))
                self._render()
        finally:
            api.close()

    def _grow(self, index: int, api: MontageApi) -> None:
        """Fetch the steps stored since the last look and add them to the plan's timeline
        (first dropping those the run undid, when it went back)."""
        plan = self.plans[index]
        assert plan.job_id is not None
        undo, plan.live.undo_from = plan.live.undo_from, None
        if undo is not None:
            with self._lock:
                plan.timeline.truncate(undo)
                plan.steps[:] = [s for s in plan.steps if s.order < undo]
                self.k = min(self.k, self.n)
        new = api.steps(plan.job_id, offset=plan.timeline.n)
        with self._lock:
            at_end = self.k >= self.n
            fresh = [s for s in new if s.order >= plan.timeline.n]
            plan.timeline.extend(fresh)
            plan.steps.extend(sorted(fresh, key=lambda s: s.order))
            plan.live.placed = max(plan.live.placed, plan.timeline.n)
            self._recolour()
            if self.follow and at_end and not self.playing:
                self.k, self.u = self.n, 0.0
        if "title" in self._gui:
            self._gui["title"].content = self._title()
        self._render(sync_sliders=True)


def _label(job: dict[str, Any] | None, design: dict[str, Any], i: int, count: int) -> str:
    name = str(design.get("name") or f"design {design.get('id')}")
    if job is None:
        return name
    params = job.get("params") or {}
    psi = f"ψ {params.get('stability', 'neighbors')}, n_max {params.get('n_max', 1)}"
    prefix = "AB"[i] + ": " if count > 1 else ""
    return f"{prefix}{name} · job {job['id']} ({psi})"


def _ended(live: LiveStatus, job: Mapping[str, Any], header: Mapping[str, Any]) -> None:
    """A finished job's outcome in words and each part not placed with its diagnosis."""
    outcome = job.get("outcome") or header.get("outcome")
    if isinstance(outcome, Mapping):
        live.outcome = str(outcome.get("words") or "") or None
    for f in (header.get("summary") or {}).get("failures") or []:
        if isinstance(f, Mapping):
            live.set_aside[str(f.get("element"))] = T.failure_text(f)
