"""A websocket bridge: a browser's connection to FastAPI, relayed to the viser server.

viser's client offers the subprotocol ``viser-v<version>`` and the server rejects any other, so
the proxy echoes it to the browser and offers it upstream; viser's messages can be large (the
meshes of a whole design), so the upstream connection has no size limit.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging

from starlette.websockets import WebSocket, WebSocketDisconnect
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake

log = logging.getLogger(__name__)


def offered_subprotocol(websocket: WebSocket) -> str | None:
    """The first subprotocol the browser offered (viser's client offers exactly one)."""
    offered = websocket.headers.get("sec-websocket-protocol", "")
    first = offered.split(",")[0].strip()
    return first or None


async def bridge(websocket: WebSocket, upstream_url: str) -> None:
    """Accept ``websocket`` and relay messages both ways to ``upstream_url`` until one closes."""
    subprotocol = offered_subprotocol(websocket)
    try:
        upstream = await connect(
            upstream_url,
            subprotocols=[subprotocol] if subprotocol else None,  # type: ignore[list-item]
            max_size=None,
            open_timeout=10,
        )
    except (OSError, InvalidHandshake, TimeoutError) as exc:
        log.warning("review proxy: cannot reach the viser server: %s", exc)
        await websocket.close(code=1011)
        return
    await websocket.accept(subprotocol=subprotocol)

    async def down() -> None:
        # viser → browser
        async for message in upstream:
            if isinstance(message, bytes):
                await websocket.send_bytes(message)
            else:
                await websocket.send_text(message)

    async def up() -> None:
        # browser → viser
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text") or "")

    tasks = [asyncio.create_task(down()), asyncio.create_task(up())]
    try:
        _done, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        for task in pending:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(
                asyncio.CancelledError, ConnectionClosed, WebSocketDisconnect, RuntimeError
            ):
                await task
    finally:
        await upstream.close()
        with contextlib.suppress(RuntimeError, WebSocketDisconnect):
            await websocket.close()
