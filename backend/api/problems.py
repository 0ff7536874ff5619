"""RFC 9457 problem details for every error the API returns.

One handler maps the domain errors of :mod:`backend.errors` (the service layer's, and the
engine's design errors it wraps); the others only give the framework's own answers (a request
that does not validate, an unknown route, a wrong method) the same shape.
"""

from __future__ import annotations

import logging
import re
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from backend.errors import PROBLEM_BASE, ServiceError
from backend.schemas.common import PROBLEM_MEDIA

log = logging.getLogger(__name__)

_HTTP_CODES = {
    400: "bad-request",
    401: "unauthorized",
    404: "not-found",
    405: "method-not-allowed",
    413: "upload-too-large",
    415: "unsupported-media-type",
    422: "invalid-input",
}


def problem_response(
    problem: dict[str, Any], headers: dict[str, str] | None = None
) -> JSONResponse:
    """A problem document as a response with its status and media type."""
    return JSONResponse(
        jsonable_encoder(problem),
        status_code=int(problem["status"]),
        media_type=PROBLEM_MEDIA,
        headers=headers,
    )


def http_problem(status: int, detail: str, code: str | None = None) -> dict[str, Any]:
    """A problem for a plain HTTP status."""
    code = code or _HTTP_CODES.get(status, f"http-{status}")
    title = code.replace("-", " ").capitalize()
    return {
        "type": PROBLEM_BASE + code,
        "title": title,
        "status": status,
        "detail": detail,
        "code": code,
    }


async def _service_error(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ServiceError)
    headers = {"WWW-Authenticate": "Bearer"} if exc.status == 401 else None
    return problem_response(exc.to_problem(), headers)


async def _validation_error(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = [
        {
            "loc": list(e.get("loc", ())),
            "msg": str(e.get("msg", "")),
            "type": str(e.get("type", "")),
        }
        for e in exc.errors()
    ]
    where = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in errors[:5])
    problem = http_problem(422, f"the request is invalid: {where}", "request-invalid")
    problem["errors"] = errors
    return problem_response(problem)


def allowed_methods(request: Request) -> list[str]:
    """Every method the published API documents at this path.

    Starlette answers a wrong method with the ``Allow`` of the first route that matched the
    path only, while a path here has one route per method (GET and POST /api/designs). A path
    documented as it is (``/api/jobs/import``) has its own methods only, not those of a
    template it also matches (``/api/jobs/{job_id}``).
    """
    app = request.app
    table: list[tuple[re.Pattern[str], set[str]]] | None = getattr(app.state, "allow_table", None)
    literal: dict[str, set[str]] | None = getattr(app.state, "allow_literal", None)
    if table is None or literal is None:
        table, literal = [], {}
        for path, operations in app.openapi().get("paths", {}).items():
            methods = {m.upper() for m in operations}
            if "{" not in path:
                literal[path] = methods
            pattern = re.compile("^" + re.sub(r"\\\{[^/]+?\\\}", "[^/]+", re.escape(path)) + "$")
            table.append((pattern, methods))
        app.state.allow_table, app.state.allow_literal = table, literal
    if request.url.path in literal:
        return sorted(literal[request.url.path])
    found: set[str] = set()
    for pattern, ops in table:
        if pattern.match(request.url.path):
            found |= ops
    return sorted(found)


async def _http_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    problem = http_problem(exc.status_code, str(exc.detail))
    headers = dict(exc.headers or {})
    if exc.status_code == 405:
        headers["Allow"] = ", ".join(allowed_methods(request))
    return problem_response(problem, headers)


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unhandled error on %s %s", request.method, request.url.path, exc_info=exc)
    return problem_response(http_problem(500, "internal error; it has been logged", "internal"))


def install_problem_handlers(app: FastAPI) -> None:
    """Register the handlers on ``app``."""
    app.add_exception_handler(ServiceError, _service_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(Exception, _unexpected)
