"""Reading a ``text/event-stream``: the review's API client and :mod:`backend.client` share it.

It imports nothing but the standard library, so a client that only follows a job's events
does not load the planner.
"""

from __future__ import annotations

from collections.abc import Iterator


def iter_sse(lines: Iterator[str]) -> Iterator[tuple[int, str, str]]:
    """(id, event, data) of each server-sent event in a stream of lines.

    The id is the last numeric ``id`` seen so far (0 before any); an event the stream ends
    in the middle of (no empty line after it) is dropped, as the SSE standard says.
    """
    ident, event = 0, "message"
    data: list[str] = []
    for line in lines:
        if not line:
            if data:
                yield ident, event, "\n".join(data)
            event, data = "message", []
            continue
        if line.startswith(":"):
            continue
        name, _, value = line.partition(":")
        value = value[1:] if value.startswith(" ") else value
        if name == "id" and value.isdigit():
            ident = int(value)
        elif name == "event":
            event = value
        elif name == "data":
            data.append(value)
