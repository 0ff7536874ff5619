"""The FastAPI application: the API under ``/api``, problems for every error.

``/`` and ``/viser`` belong to the frontend (the static pages and the 3D review's websocket
proxy): when the ``frontend`` package has a module ``frontend.web`` with an ``APIRouter``
named ``router``, it is included after the API, so that ``/api`` always wins. No API route
lives outside ``/api``, and nothing is mounted at ``/`` as StaticFiles (it would answer the
API's wrong-method requests with its own ``Allow``).
"""

from __future__ import annotations

import base64
import hashlib
import importlib.util
import logging
import re
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import APIRouter, FastAPI
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.openapi.utils import get_openapi
from fastapi.responses import HTMLResponse

from backend.api.problems import install_problem_handlers
from backend.api.routes import designs, jobs, meta, plans, reports, session
from backend.api.security import SecurityMiddleware
from backend.api.state import ServiceState, start_services
from backend.schemas.common import PROBLEM_MEDIA
from backend.settings import Settings

log = logging.getLogger(__name__)

#: The API's browsable docs: Swagger UI from its CDN, started by one inline script that the
#: page's own CSP admits by its hash (every other page admits no inline script at all).
SWAGGER_CDN = "https://cdn.jsdelivr.net"


def _docs_page() -> HTMLResponse:
    """Swagger UI for ``/api/openapi.json``."""
    page = get_swagger_ui_html(openapi_url="/api/openapi.json", title="Montage - Swagger UI")
    body = bytes(page.body).decode("utf-8")
    hashes = " ".join(
        "'sha256-" + base64.b64encode(hashlib.sha256(s.encode()).digest()).decode() + "'"
        for s in re.findall(r"<script>(.*?)</script>", body, re.S)
    )
    csp = (
        f"default-src 'self'; script-src {SWAGGER_CDN} {hashes}; style-src {SWAGGER_CDN}; "
        "img-src 'self' data: https://fastapi.tiangolo.com; connect-src 'self'; "
        "object-src 'none'; base-uri 'none'; frame-ancestors 'none'"
    )
    return HTMLResponse(body, headers={"Content-Security-Policy": csp})


def api_router() -> APIRouter:
    """Every API route, to be included under ``/api``."""
    router = APIRouter()
    for module in (meta, designs, jobs, plans, reports, session):
        router.include_router(module.router)
    return router


def _clean_openapi(spec: dict[str, Any], auth: str) -> dict[str, Any]:
    # FastAPI lists an error response under the route's own media type too (JSON, or
    # text/event-stream for the stream); a problem is only ever application/problem+json.
    for path in spec.get("paths", {}).values():
        for operation in path.values():
            if auth == "local":
                # The single-user mode asks for no credentials; say so.
                operation.pop("security", None)
                operation.get("responses", {}).pop("401", None)
            for response in operation.get("responses", {}).values():
                content = response.get("content", {})
                if PROBLEM_MEDIA in content:
                    response["content"] = {PROBLEM_MEDIA: content[PROBLEM_MEDIA]}
    if auth == "local":
        spec.get("components", {}).pop("securitySchemes", None)
    return spec


def _include_frontend(app: FastAPI) -> None:
    if importlib.util.find_spec("frontend.web") is None:
        return
    web = importlib.import_module("frontend.web")
    app.include_router(web.router)


def create_app(settings: Settings | None = None, state: ServiceState | None = None) -> FastAPI:
    """The application. Its lifespan starts the services (migrations, workers, reaper) unless a
    ``state`` is given, and stops them on shutdown."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        own = state is None
        app.state.montage = start_services(settings) if own else state
        try:
            yield
        finally:
            if own:
                app.state.montage.close()

    app = FastAPI(
        title="Montage",
        summary="Construction plans for a crane and a mobile robot.",
        version="1",
        lifespan=lifespan,
        openapi_url="/api/openapi.json",
        docs_url=None,
        redoc_url=None,
    )
    install_problem_handlers(app)

    app.add_middleware(SecurityMiddleware, settings=settings)
    app.add_api_route("/api/docs", _docs_page, include_in_schema=False)
    app.include_router(api_router(), prefix="/api")
    _include_frontend(app)

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = _clean_openapi(
                get_openapi(
                    title=app.title,
                    version=app.version,
                    summary=app.summary,
                    routes=app.routes,
                ),
                settings.auth,
            )
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app
