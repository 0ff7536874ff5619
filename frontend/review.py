"""The 3D review: a viser server in the service's process, one session per reviewer.

viser is a websockets server, not ASGI, so it cannot be mounted in FastAPI: the hub runs it on
a free loopback port, and :mod:`frontend.web` serves viser's page at ``/viser/jobs/{ids}/`` and
proxies the page's websocket to it. The proxy first registers what the reviewer asked for
(:class:`ReviewRequest`: jobs, credentials) under a one-time key and opens the upstream
connection at ``/session/{key}``; when viser reports the new client, the hub reads the path of
its connection, finds the request, and starts a :class:`~frontend._session.ReviewSession` for
that client alone.
"""

from __future__ import annotations

import logging
import secrets
import socket
import threading
import time
from typing import Any

import viser

from frontend._designs import DesignCache
from frontend._session import ReviewRequest as ReviewRequest
from frontend._session import ReviewSession as ReviewSession

log = logging.getLogger(__name__)

#: Seconds a registered request waits for its websocket before it is dropped.
PENDING_SECONDS = 60.0
#: Path prefix of the upstream connections the proxy opens.
SESSION_PREFIX = "/session/"

__all__ = ["ReviewHub", "ReviewRequest", "ReviewSession", "connection_path"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def connection_path(server: viser.ViserServer, client_id: int) -> str | None:
    """The request path of a client's websocket connection (None when it cannot be read).

    viser 1.1.1 keeps the live connections of its websockets server in
    ``_websock_server._live_connections`` before it calls the connect callbacks; there is no
    public accessor, so this one place reads it (``tests/frontend`` pins the behaviour).
    """
    ws = getattr(server, "_websock_server", None)
    connections = getattr(ws, "_live_connections", None)
    if not isinstance(connections, dict):
        return None
    conn = connections.get(client_id)
    request = getattr(conn, "request", None)
    path = getattr(request, "path", None)
    return str(path) if path is not None else None


class ReviewHub:
    """The viser server and the sessions of its reviewers."""

    def __init__(self, designs: DesignCache | None = None) -> None:
        self.designs = designs or DesignCache()
        self.port = _free_port()
        self.server = viser.ViserServer(
            host="127.0.0.1", port=self.port, label="Montage review", verbose=False
        )
        self.port = int(self.server.get_port())
        self._lock = threading.Lock()
        self._pending: dict[str, tuple[float, ReviewRequest]] = {}
        self._sessions: dict[int, ReviewSession] = {}
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        log.info("3D review (viser %s) on 127.0.0.1:%d", viser.__version__, self.port)

    @property
    def upstream(self) -> str:
        """The websocket URL of the viser server (loopback)."""
        return f"ws://127.0.0.1:{self.port}"

    def register(self, request: ReviewRequest) -> str:
        """Remember a request for the next connection; returns its upstream URL."""
        key = secrets.token_urlsafe(16)
        now = time.monotonic()
        with self._lock:
            for k, (at, _r) in list(self._pending.items()):
                if now - at > PENDING_SECONDS:
                    del self._pending[k]
            self._pending[key] = (now, request)
        return f"{self.upstream}{SESSION_PREFIX}{key}"

    def sessions(self) -> list[ReviewSession]:
        """The sessions open now."""
        with self._lock:
            return list(self._sessions.values())

    def _take(self, client_id: int) -> ReviewRequest | None:
        path = connection_path(self.server, client_id) or ""
        key = path.rpartition(SESSION_PREFIX)[2] if SESSION_PREFIX in path else None
        with self._lock:
            if key is not None:
                entry = self._pending.pop(key, None)
            elif len(self._pending) == 1:
                # The path could not be read: the only waiting request is this one.
                entry = self._pending.popitem()[1]
            else:
                entry = None
        return entry[1] if entry is not None else None

    def _connect(self, client: Any) -> None:
        request = self._take(client.client_id)
        if request is None:
            client.gui.add_markdown(
                "**No review was requested on this connection.** Open the review from a job or "
                "plan page of Montage."
            )
            return
        session = ReviewSession(client, request, self.designs)
        with self._lock:
            self._sessions[client.client_id] = session
        session.start()

    def _disconnect(self, client: Any) -> None:
        with self._lock:
            session = self._sessions.pop(client.client_id, None)
        if session is not None:
            session.close()

    def stop(self) -> None:
        """End every session and stop the viser server."""
        with self._lock:
            sessions = list(self._sessions.values())
            self._sessions.clear()
        for s in sessions:
            s.close()
        self.server.stop()
