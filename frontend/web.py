"""The browser's side of the service: the pages at ``/`` and the 3D review at ``/viser``.

``backend.api.app`` includes :data:`router` after the API, so ``/api`` always wins. The pages
are plain HTML, CSS and JavaScript from ``frontend/static`` (no build step) that call ``/api``
themselves; they are served by routes, not by StaticFiles at ``/``.

Routes:
    ``/``                       designs and jobs, with live progress
    ``/upload``                 upload a design (drag and drop), validation, preview
    ``/jobs/{id}``              one job: live progress, time per subgoal, cancel
    ``/plans/{id}``             one plan: summary (Table III), steps, downloads
    ``/assets/{file}``          the pages' scripts and style sheet
    ``/designs/{id}/preview.svg``  a design drawn in SVG
    ``/viser/?job=ID&compare=ID``  redirects to the review of one job or two side by side
    ``/viser/jobs/{ids}/``      the 3D review (viser's page; its websocket is proxied)
    ``/viser/designs/{id}/``    a design alone in 3D
    ``/viser-client/{file}``    viser's client, unpacked and served from this origin

The review's websocket carries no ``Authorization`` header; with token authentication the
``montage_session`` cookie (HttpOnly, set by the login exchange) carries the token, which the
proxy hands to the review session.
"""

from __future__ import annotations

import logging
import re
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Annotated, Any
from urllib.parse import urlencode

import anyio
import httpx
from fastapi import APIRouter, FastAPI, Request, WebSocket
from fastapi import Path as PathParam
from fastapi.responses import FileResponse, RedirectResponse, Response

from frontend._client import CLIENT_PREFIX, installed_client
from frontend._designs import DesignCache
from frontend._proxy import bridge
from frontend.preview import preview_svg

log = logging.getLogger(__name__)

STATIC = Path(__file__).resolve().parent / "static"
#: The HttpOnly session cookie of token mode, set by the API's login exchange (``POST
#: /api/session``): it carries the token where no header can (3D review, images).
TOKEN_COOKIE = "montage_session"
#: Largest id in a path (the API's own limit).
MAX_ID = 2**31 - 1

_ASSET = re.compile(r"^[a-z0-9][a-z0-9_-]*\.(js|css|svg|png|ico)$")
_MEDIA = {
    "js": "text/javascript; charset=utf-8",
    "css": "text/css; charset=utf-8",
    "svg": "image/svg+xml",
    "png": "image/png",
    "ico": "image/x-icon",
}
_NO_CACHE = {"Cache-Control": "no-cache"}

IdPath = Annotated[int, PathParam(ge=1, le=MAX_ID)]


class FrontendState:
    """What the frontend holds per app: loaded designs and, once asked for, the review hub."""

    def __init__(self) -> None:
        self.designs = DesignCache()
        self._hub: Any = None
        self._lock = threading.Lock()

    def hub(self) -> Any:
        """The review hub, started on first use (blocking: call from a worker thread)."""
        with self._lock:
            if self._hub is None:
                from frontend.review import ReviewHub

                self._hub = ReviewHub(self.designs)
            return self._hub

    def close(self) -> None:
        """Stop the review hub if it was started."""
        with self._lock:
            hub, self._hub = self._hub, None
        if hub is not None:
            hub.stop()


def frontend_state(app: Any) -> FrontendState:
    """The app's :class:`FrontendState` (created on first use)."""
    state = getattr(app.state, "montage_frontend", None)
    if state is None:
        state = FrontendState()
        app.state.montage_frontend = state
    return state


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    try:
        yield
    finally:
        state = getattr(app.state, "montage_frontend", None)
        if state is not None:
            await anyio.to_thread.run_sync(state.close)


router = APIRouter(lifespan=_lifespan, include_in_schema=False)


# --- pages ---------------------------------------------------------------------------------


def _page(name: str) -> FileResponse:
    return FileResponse(STATIC / name, media_type="text/html; charset=utf-8", headers=_NO_CACHE)


@router.get("/")
def home_page() -> FileResponse:
    """Designs and jobs, with live progress of the running ones."""
    return _page("index.html")


@router.get("/upload")
def upload_page() -> FileResponse:
    """Upload a design: drag and drop, validation messages by element, preview."""
    return _page("upload.html")


@router.get("/jobs/{job_id}")
def job_page(job_id: IdPath) -> FileResponse:
    """One job: live progress, the time per subgoal, cancel, links to its plan and review."""
    return _page("job.html")


@router.get("/plans/{job_id}")
def plan_page(job_id: IdPath) -> FileResponse:
    """One plan: summary as Table III, the steps, downloads, comparison."""
    return _page("plan.html")


@router.get("/assets/{name}")
def asset(name: str) -> Response:
    """A script, style sheet or picture of the pages."""
    path = STATIC / name
    if not _ASSET.match(name) or not path.is_file():
        return Response("not found", status_code=404, media_type="text/plain")
    return FileResponse(path, media_type=_MEDIA[name.rsplit(".", 1)[1]], headers=_NO_CACHE)


# --- preview ---------------------------------------------------------------------------------


def _base_url(scope: Any) -> str:
    """The API of this very server, on the address the request came in on."""
    host, port = scope.get("server") or ("127.0.0.1", 8000)
    if host in ("0.0.0.0", "", None):
        host = "127.0.0.1"
    elif host == "::":
        host = "::1"
    if ":" in str(host):
        host = f"[{host}]"
    return f"http://{host}:{port}"


def _token(headers: Any, cookies: Any) -> str | None:
    auth = headers.get("authorization", "")
    if auth.lower().startswith("bearer "):
        return str(auth[7:].strip()) or None
    token = cookies.get(TOKEN_COOKIE)
    return str(token) if token else None


@router.get("/designs/{design_id}/preview.svg")
async def design_preview(design_id: IdPath, request: Request) -> Response:
    """The design drawn in SVG (read over the API with the caller's credentials)."""
    token = _token(request.headers, request.cookies)
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    # The API is asked in process (no socket): same routes, same checks.
    transport = httpx.ASGITransport(app=request.app)
    async with httpx.AsyncClient(
        transport=transport, base_url="http://127.0.0.1", headers=headers, timeout=60
    ) as client:
        r = await client.get(f"/api/designs/{design_id}")
        if r.status_code != 200:
            return Response(
                r.content, status_code=r.status_code, media_type=r.headers.get("content-type")
            )
        doc = r.json()
        f = await client.get(f"/api/designs/{design_id}/file")
        if f.status_code != 200:
            return Response(
                f.content, status_code=f.status_code, media_type=f.headers.get("content-type")
            )
    data = f.content
    cache = frontend_state(request.app).designs

    def render() -> str:
        design = cache.get(doc, lambda: data)
        return preview_svg(design, str(doc.get("name") or ""))

    svg = await anyio.to_thread.run_sync(render)
    return Response(
        svg, media_type="image/svg+xml", headers={"Cache-Control": "private, max-age=60"}
    )


# --- the 3D review -----------------------------------------------------------------------------


#: Query parameters with which viser's stock client would connect elsewhere or play a file.
_FOREIGN_PARAMS = ("websocket", "playbackPath")


def _review_html(request: Request) -> Response:
    """Montage's page around viser's client; it connects only to this page's own websocket.

    viser's client writes its server into the address (``?websocket=``, on a reload too);
    the patched client no longer reads it, and the page is served from the address without it.
    """
    params = request.query_params
    if any(p in params for p in _FOREIGN_PARAMS):
        kept = urlencode([(k, v) for k, v in params.multi_items() if k not in _FOREIGN_PARAMS])
        return RedirectResponse(request.url.path + (f"?{kept}" if kept else ""), status_code=303)
    return _page("review.html")


@router.get(CLIENT_PREFIX + "{name}")
def viser_client_file(name: str) -> Response:
    """viser's client, unpacked from its package and served from this origin."""
    found = installed_client().get(name)
    if found is None:
        return Response("not found", status_code=404, media_type="text/plain")
    text, media = found
    return Response(text, media_type=media, headers={"Cache-Control": "private, max-age=3600"})


def _job_ids(text: str) -> tuple[int, ...] | None:
    parts = text.split(",")
    if not 1 <= len(parts) <= 2 or not all(p.isdigit() and len(p) <= 10 for p in parts):
        return None
    ids = tuple(int(p) for p in parts)
    return ids if all(1 <= i <= MAX_ID for i in ids) else None


@router.get("/viser")
@router.get("/viser/")
def review_redirect(
    job: int | None = None, compare: int | None = None, design: int | None = None
) -> RedirectResponse:
    """``/viser/?job=5&compare=7`` → the review of job 5 beside job 7; ``?design=3`` → the
    design alone; without parameters, the designs and jobs page."""
    if job is not None:
        ids = f"{job},{compare}" if compare is not None and compare != job else str(job)
        return RedirectResponse(f"/viser/jobs/{ids}/", status_code=307)
    if design is not None:
        return RedirectResponse(f"/viser/designs/{design}/", status_code=307)
    return RedirectResponse("/", status_code=307)


@router.get("/viser/jobs/{ids}")
@router.get("/viser/jobs/{ids}/")
def review_page(ids: str, request: Request) -> Response:
    """The review page; its client opens its websocket at this same path."""
    if _job_ids(ids) is None:
        return Response("not a job id (or two, comma-separated)", status_code=404)
    return _review_html(request)


@router.get("/viser/designs/{design_id}")
@router.get("/viser/designs/{design_id}/")
def design_review_page(design_id: IdPath, request: Request) -> Response:
    """The review page of a design alone."""
    return _review_html(request)


async def _review_socket(websocket: WebSocket, jobs: tuple[int, ...], design: int | None) -> None:
    from frontend.review import ReviewRequest

    state = frontend_state(websocket.app)
    hub = await anyio.to_thread.run_sync(state.hub)
    request = ReviewRequest(
        base_url=_base_url(websocket.scope),
        token=_token(websocket.headers, websocket.cookies),
        jobs=jobs,
        design=design,
    )
    await bridge(websocket, hub.register(request))


@router.websocket("/viser/jobs/{ids}")
@router.websocket("/viser/jobs/{ids}/")
async def review_socket(websocket: WebSocket, ids: str) -> None:
    """The review's websocket, relayed to the viser server for a session of its own."""
    jobs = _job_ids(ids)
    if jobs is None:
        await websocket.close(code=1008)
        return
    await _review_socket(websocket, jobs, None)


@router.websocket("/viser/designs/{design_id}")
@router.websocket("/viser/designs/{design_id}/")
async def design_review_socket(websocket: WebSocket, design_id: int) -> None:
    """The websocket of a design's 3D view."""
    if not 1 <= design_id <= MAX_ID:
        await websocket.close(code=1008)
        return
    await _review_socket(websocket, (), design_id)


__all__ = ["FrontendState", "frontend_state", "router"]
