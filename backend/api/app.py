"""The FastAPI application: the API under ``/api``, problems for every error.

``/`` and ``/viser`` belong to the frontend (the static pages and the 3D review's websocket
proxy): when the ``frontend`` package has a module ``frontend.web`` with an ``APIRouter``
named ``router``, it is included after the API, so that ``/api`` always wins. No API route
lives outside ``/api``, and nothing is mounted at ``/`` as StaticFiles (it would answer the
API's wrong-method requests with its own ``Allow``).
"""

from __future__ import annotations

import importlib.util
import logging
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import asynccontextmanager
from typing import Any

from fastapi import APIRouter, FastAPI, Request, Response
from fastapi.openapi.utils import get_openapi

from backend.api.problems import http_problem, install_problem_handlers, problem_response
from backend.api.routes import designs, jobs, meta, plans, reports
from backend.api.state import ServiceState, start_services
from backend.schemas.common import PROBLEM_MEDIA
from backend.settings import Settings

log = logging.getLogger(__name__)

#: Multipart framing and form fields on top of the file itself.
MULTIPART_OVERHEAD = 256 * 1024


def api_router() -> APIRouter:
    """Every API route, to be included under ``/api``."""
    router = APIRouter()
    for module in (meta, designs, jobs, plans, reports):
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
        docs_url="/api/docs",
        redoc_url=None,
    )
    install_problem_handlers(app)

    @app.middleware("http")
    async def _limit_upload(
        request: Request, call_next: Callable[[Request], Awaitable[Response]]
    ) -> Response:
        # Refuse an announced oversize body before it is read and spooled to disk.
        length = request.headers.get("content-length", "")
        if length.isdigit() and int(length) > settings.max_upload_bytes + MULTIPART_OVERHEAD:
            problem = http_problem(
                413,
                f"the request has {length} bytes; uploads are limited to "
                f"{settings.max_upload_bytes}",
                "upload-too-large",
            )
            problem["limit"] = settings.max_upload_bytes
            return problem_response(problem)
        return await call_next(request)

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
