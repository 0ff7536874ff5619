"""The edge of the service: security headers, where requests may come from, how big they may be.

One ASGI middleware, outside every route, so that it holds for the API, the pages, the 3D
review and its websocket alike:

- every HTTP response carries a strict Content-Security-Policy (scripts only from this origin,
  no inline script), ``frame-ancestors 'none'`` with ``X-Frame-Options: DENY``, ``nosniff``
  and a ``Referrer-Policy``; a response that sets its own CSP (the API docs) keeps it;
- in local mode (no credentials, loopback only) a request must name this machine in its
  ``Host`` header (a DNS-rebinding page names its own domain);
- a state-changing request or a websocket from a page of another origin is refused
  (``Origin`` / ``Sec-Fetch-Site``): local mode has no credentials, and token mode's pages and
  the review's websocket carry the session cookie;
- a request body is counted while it streams, with or without ``Content-Length``: past the
  limit the request ends with a 413 problem, before any route has done work on it.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any
from urllib.parse import urlsplit

from starlette.datastructures import Headers

from backend.api.problems import http_problem, problem_response
from backend.settings import Settings

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

#: Multipart framing and form fields on top of the file itself.
MULTIPART_OVERHEAD = 256 * 1024
#: Scripts and connections from this origin only; viser's client needs WebAssembly (its zstd
#: decoder), workers made from blobs (its mesh decoders) and inline style attributes (React).
CSP = (
    "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'; "
    "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; font-src 'self' data:; "
    "connect-src 'self' data: blob:; worker-src 'self' blob:; frame-src 'none'; "
    "object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'"
)
SECURITY_HEADERS = {
    "x-content-type-options": "nosniff",
    "x-frame-options": "DENY",
    "referrer-policy": "same-origin",
    "cross-origin-opener-policy": "same-origin",
}
#: Methods that change nothing; any other one from a foreign page is refused in local mode.
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})


class BodyTooLargeError(Exception):
    """The request body passed the limit while it was read."""


def host_name(host: str) -> str:
    """The name in a ``Host`` header, without port and brackets, lower case."""
    host = host.strip().lower()
    if host.startswith("["):
        return host[1 : host.find("]")] if "]" in host else host
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


def _own_origin(headers: Headers, scheme: str) -> str:
    scheme = {"ws": "http", "wss": "https"}.get(scheme, scheme)
    return f"{scheme}://{headers.get('host', '').lower()}"


def foreign_origin(headers: Headers, scheme: str) -> str | None:
    """What says the request comes from a page of another origin (None: nothing does)."""
    site = headers.get("sec-fetch-site", "").lower()
    if site in ("cross-site", "same-site"):
        return f"Sec-Fetch-Site: {site}"
    origin = headers.get("origin")
    if origin is None:
        return None
    parts = urlsplit(origin.lower())
    if origin == "null" or f"{parts.scheme}://{parts.netloc}" != _own_origin(headers, scheme):
        return f"Origin: {origin}"
    return None


class SecurityMiddleware:
    """The checks and headers above, around ``app``."""

    def __init__(self, app: ASGIApp, settings: Settings) -> None:
        self.app = app
        self.settings = settings
        self.limit = settings.max_upload_bytes + MULTIPART_OVERHEAD
        self.hosts = (
            LOOPBACK_NAMES
            | {host_name(settings.host)}
            | {host_name(h) for h in settings.allowed_hosts}
        )

    def _refusal(self, scope: Scope) -> tuple[int, str, str] | None:
        headers = Headers(scope=scope)
        local = self.settings.auth == "local"
        if local and host_name(headers.get("host", "")) not in self.hosts:
            return (
                421,
                f"this server answers only to {', '.join(sorted(self.hosts))} in local mode; "
                "open it by one of these names (or serve with --auth token)",
                "unknown-host",
            )
        websocket = scope["type"] == "websocket"
        # Local mode has no credentials, and token mode's pages carry a cookie: a foreign page
        # may do neither. Scripts send no Origin and are not refused.
        if scope.get("method") not in SAFE_METHODS or websocket:
            why = foreign_origin(headers, scope.get("scheme", "http"))
            if why is not None:
                return (
                    403,
                    f"a page of another site may not act on this server ({why}); "
                    "use Montage's own pages, or the API without a browser",
                    "cross-site-request",
                )
        return None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        refusal = self._refusal(scope)
        if scope["type"] == "websocket":
            if refusal is not None:
                await send({"type": "websocket.close", "code": 1008, "reason": refusal[2]})
                return
            await self.app(scope, receive, send)
            return

        async def send_secured(message: Message) -> None:
            if message["type"] == "http.response.start":
                raw = list(message.get("headers", []))
                names = {k.lower() for k, _ in raw}
                if b"content-security-policy" not in names:
                    raw.append((b"content-security-policy", CSP.encode()))
                raw += [
                    (k.encode(), v.encode())
                    for k, v in SECURITY_HEADERS.items()
                    if k.encode() not in names
                ]
                message = {**message, "headers": raw}
            await send(message)

        if refusal is not None:
            await self._problem(scope, receive, send_secured, *refusal)
            return
        length = Headers(scope=scope).get("content-length", "")
        if length.isdigit() and int(length) > self.limit:
            await self._too_large(scope, receive, send_secured, f"the request has {length} bytes")
            return
        await self._counted(scope, receive, send_secured)

    async def _counted(self, scope: Scope, receive: Receive, send: Send) -> None:
        seen = 0
        over = False
        started = False

        async def counting_receive() -> Message:
            nonlocal seen, over
            if over:
                raise BodyTooLargeError
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit:
                    over = True
                    raise BodyTooLargeError
            return message

        async def guarded_send(message: Message) -> None:
            nonlocal started
            # A route (or FastAPI's form parser) that turned the error into its own response
            # is overruled: the answer is the 413.
            if over:
                return
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, counting_receive, guarded_send)
        except BodyTooLargeError:
            if started:
                raise
        if over and not started:
            await self._too_large(scope, receive, send, "the request body grew past the limit")

    async def _too_large(self, scope: Scope, receive: Receive, send: Send, what: str) -> None:
        limit = self.settings.max_upload_bytes
        problem = http_problem(
            413, f"{what}; uploads are limited to {limit} bytes", "upload-too-large"
        )
        problem["limit"] = limit
        await problem_response(problem, {"Connection": "close"})(scope, receive, send)

    async def _problem(
        self, scope: Scope, receive: Receive, send: Send, status: int, detail: str, code: str
    ) -> None:
        await problem_response(http_problem(status, detail, code))(scope, receive, send)


__all__ = ["CSP", "SECURITY_HEADERS", "SecurityMiddleware", "foreign_origin", "host_name"]
