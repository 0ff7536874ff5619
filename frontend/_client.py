"""viser's browser client, served from Montage's own origin as plain files.

viser ships its client as one ``index.html`` whose inline script unpacks the app (zstd in
WebAssembly) and injects it as an inline module; it also connects to whatever server the
``?websocket=`` parameter names and plays back any ``?playbackPath=`` file. Neither fits a
strict Content-Security-Policy nor a review that must talk only to its own server, so the
package's page is unpacked here once, in Python:

- ``viser.js``: the app, with the ``websocket`` and ``playbackPath`` parameters no longer read
  (the client then connects to the websocket at its own address);
- ``viser.css``: its style sheet;
- ``loader.js``: viser's own loader up to where it has compiled the zstd WebAssembly (the app's
  decoders use it), then the two files above by URL instead of inline.

The page itself is ``static/review.html``. A viser version whose client looks different fails
here with a :class:`ClientBuildError` rather than serving an unpatched client.
"""

from __future__ import annotations

import html
import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path

#: Where the files below are served.
CLIENT_PREFIX = "/viser-client/"
#: The 88-character alphabet of viser's packing (see its loader's ``de``).
_ALPHABET = (
    "!#$%()*+,-./0123456789:;=?@ABCDEFGHIJKLMNOPQRSTUVWXYZ[\\]^_abcdefghijklmnopqrstuvwxyz{|}~"
)
_DIGIT = {c: i for i, c in enumerate(_ALPHABET)}
_TAG = re.compile(r'<script data-p="([^"]*)" data-ss="(\d+)" data-cs="(\d+)">(.*?)</script>', re.S)
#: The loader's code up to here compiles the WebAssembly and publishes it; the rest unpacks the
#: inline payload, which the files replace.
_INIT_DONE = "await init();"
#: (what the client does, what it does instead): the connection target and playback file come
#: from the page's own address only.
_PATCHES = (
    ("new URLSearchParams(window.location.search).getAll(d7)", "[]"),
    ("r=n.get(`playbackPath`)", "r=null"),
)


class ClientBuildError(RuntimeError):
    """The installed viser's client is not the shape this module knows how to serve."""


@dataclass(frozen=True)
class ClientFiles:
    """The client's three files, as served."""

    loader: str
    script: str
    style: str

    def get(self, name: str) -> tuple[str, str] | None:
        """``(text, media type)`` of a file by name, or None."""
        return {
            "loader.js": (self.loader, "text/javascript; charset=utf-8"),
            "viser.js": (self.script, "text/javascript; charset=utf-8"),
            "viser.css": (self.style, "text/css; charset=utf-8"),
        }.get(name)


def _unpack(text: str) -> bytes:
    out = bytearray()
    whole = len(text) // 5 * 5
    for i in range(0, whole, 5):
        v = 0
        for c in text[i : i + 5]:
            v = v * 88 + _DIGIT[c]
        out += v.to_bytes(4, "big")
    rest = len(text) % 5
    if rest:
        v = 0
        for c in text[whole:]:
            v = v * 88 + _DIGIT[c]
        out += v.to_bytes(rest - 1, "big")
    return bytes(out)


def client_files(page: str) -> ClientFiles:
    """The three files made from viser's ``index.html`` text ``page``."""
    import zstandard

    match = _TAG.search(page)
    if match is None:
        raise ClientBuildError("viser's index.html has no packed client script")
    packed, ss, cs, loader = html.unescape(match[1]), int(match[2]), int(match[3]), match[4]
    raw = zstandard.ZstdDecompressor().decompress(_unpack(packed), max_output_size=ss + cs)
    if len(raw) != ss + cs:
        raise ClientBuildError("viser's packed client has not the announced size")
    style, script = raw[:ss].decode("utf-8"), raw[ss:].decode("utf-8")
    for old, new in _PATCHES:
        if script.count(old) != 1:
            raise ClientBuildError(f"viser's client does not read its parameters as {old!r}")
        script = script.replace(old, new)
    cut = loader.find(_INIT_DONE)
    if cut < 0 or "document.currentScript" not in loader:
        raise ClientBuildError("viser's loader has not the expected shape")
    loader = (
        loader[: cut + len(_INIT_DONE)]
        + f'const l=document.createElement("link");l.rel="stylesheet";'
        f'l.href="{CLIENT_PREFIX}viser.css";document.head.appendChild(l);'
        f'const e=document.createElement("script");e.type="module";'
        f'e.src="{CLIENT_PREFIX}viser.js";document.head.appendChild(e);}})();\n'
    )
    return ClientFiles(loader=loader, script=script, style=style)


@cache
def installed_client() -> ClientFiles:
    """The files of the installed viser's client (unpacked on first use)."""
    import viser

    page = Path(viser.__file__).parent / "client" / "build" / "index.html"
    return client_files(page.read_text("utf-8"))


__all__ = ["CLIENT_PREFIX", "ClientBuildError", "ClientFiles", "client_files", "installed_client"]
