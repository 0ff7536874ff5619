"""What an upload must pass before the engine's loader parses a single mesh.

The loader validates the design fully, but only after reading every mesh: a small
``design.json`` of 100,000 elements took 52 s of CPU before the element limit refused it, and
one nested 100,000 levels deep crashed the JSON parser. These checks read only the archive's
directory and ``design.json`` or ``elements.json`` (or a glTF's JSON), and refuse with a
problem each:

- a member whose unpacked size passes the unpacked limit (413, before it is inflated);
- JSON nested deeper than :data:`MAX_JSON_DEPTH` (422), found by a scan that builds nothing;
- more elements than the limit (413);
- a design name or element id with NUL, a lone surrogate or another control character (422,
  naming the field): such text breaks the store (PostgreSQL refuses NUL) and every page.
"""

from __future__ import annotations

import io
import json
import re
import zipfile
from pathlib import PurePosixPath
from typing import Any

from backend.errors import InvalidInputError, PayloadTooLargeError
from backend.settings import Settings

#: Deeper than any design needs (a design.json is about four levels deep).
MAX_JSON_DEPTH = 64
#: Characters no name or id may hold: C0 controls, DEL, C1 controls and lone surrogates.
BAD_TEXT = re.compile(r"[\x00-\x1f\x7f-\x9f\ud800-\udfff]")
_ZIP_MAGIC = b"PK\x03\x04"
_GLB_MAGIC = b"glTF"


def bad_character(text: str) -> str | None:
    """How the first forbidden character of ``text`` is named (None: there is none)."""
    found = BAD_TEXT.search(text)
    if found is None:
        return None
    c = found.group()
    kind = "a lone surrogate" if "\ud800" <= c <= "\udfff" else "a control character"
    if c == "\x00":
        kind = "a NUL byte"
    return f"{kind} (U+{ord(c):04X}) at position {found.start() + 1}"


def check_text(value: str, field: str, what: str, element: str | None = None) -> None:
    """Refuse ``value`` with a 422 naming ``field`` when it holds a forbidden character."""
    bad = bad_character(value)
    if bad is not None:
        extra: dict[str, Any] = {"field": field}
        if element is not None:
            # Shown escaped: a lone surrogate cannot even be encoded into the problem.
            extra["element"] = BAD_TEXT.sub(lambda m: f"\\u{ord(m.group()):04x}", element)
        raise InvalidInputError(
            f"{what} {value!r} contains {bad}; use printable characters only",
            code="text-invalid",
            **extra,
        )


def json_depth(data: bytes) -> int:
    """The deepest nesting of arrays and objects in JSON text, without parsing it."""
    depth = deepest = 0
    in_string = escaped = False
    for byte in data:
        if in_string:
            if escaped:
                escaped = False
            elif byte == 0x5C:  # backslash
                escaped = True
            elif byte == 0x22:
                in_string = False
        elif byte == 0x22:
            in_string = True
        elif byte in (0x5B, 0x7B):
            depth += 1
            deepest = max(deepest, depth)
        elif byte in (0x5D, 0x7D):
            depth -= 1
    return deepest


def check_json_depth(text: bytes, field: str) -> None:
    """Refuse JSON nested deeper than :data:`MAX_JSON_DEPTH` with a 422 naming ``field``."""
    if json_depth(text) > MAX_JSON_DEPTH:
        raise InvalidInputError(
            f"the JSON of {field} is nested deeper than {MAX_JSON_DEPTH} levels",
            code="json-too-deep",
            field=field,
            limit=MAX_JSON_DEPTH,
        )


def _design_json(data: bytes, settings: Settings) -> tuple[str, bytes] | None:
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
    except (zipfile.BadZipFile, ValueError):
        return None  # the loader names what is wrong with it
    infos = archive.infolist()
    for info in infos:
        if info.file_size > settings.max_unpacked_bytes:
            raise PayloadTooLargeError(
                f"{info.filename!r} unpacks to {info.file_size} bytes; the limit is "
                f"{settings.max_unpacked_bytes}",
                code="zip-too-large",
                field=info.filename,
                limit=settings.max_unpacked_bytes,
            )
    for name in ("design.json", "elements.json"):
        for info in infos:
            parts = PurePosixPath(info.filename).parts
            if parts and parts[-1] == name and len(parts) <= 2:
                try:
                    return name, archive.read(info)
                except (zipfile.BadZipFile, OSError, RuntimeError, ValueError):
                    return None
    return None


def _gltf_json(data: bytes) -> bytes | None:
    if data[:4] == _GLB_MAGIC and len(data) >= 20:
        length = int.from_bytes(data[12:16], "little")
        return data[20 : 20 + length]
    if data[:1] in (b"{", b" ", b"\n", b"\r", b"\t"):
        return data
    return None


def _items(items: list[Any], field: str, key: str, what: str, settings: Settings) -> None:
    """The element count of a design's ``elements`` or a glTF's ``nodes``, and each one's
    id (its ``key``) checked for bad characters, before any mesh is parsed."""
    if len(items) > settings.max_elements:
        raise PayloadTooLargeError(
            f"the {what} has {len(items)} {field}; the limit is {settings.max_elements}",
            code="too-many-elements",
            field=field,
            limit=settings.max_elements,
        )
    for i, item in enumerate(items):
        eid = item.get(key) if isinstance(item, dict) else None
        if isinstance(eid, str):
            check_text(eid, f"{field}[{i}].{key}", "the element id", element=eid)


def check_upload(data: bytes, filename: str | None, settings: Settings) -> None:
    """Refuse ``data`` when its structure passes a limit or its names hold bad characters."""
    if filename is not None:
        check_text(filename, "file", "the file name")
    if data[:4] == _ZIP_MAGIC:
        found = _design_json(data, settings)
    else:
        gltf = _gltf_json(data)
        found = ("file", gltf) if gltf is not None else None
    if found is None:
        return
    field, text = found
    check_json_depth(text, field)
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError):
        return  # the loader names the position of the error
    if isinstance(doc, dict) and isinstance(doc.get("name"), str):
        check_text(doc["name"], "name", "the design name")
    items = doc.get("elements" if field != "file" else "nodes") if isinstance(doc, dict) else None
    if isinstance(items, list):
        if field != "file":
            _items(items, "elements", "id", "design", settings)
        else:
            _items(items, "nodes", "name", "glTF", settings)


__all__ = [
    "MAX_JSON_DEPTH",
    "bad_character",
    "check_json_depth",
    "check_text",
    "check_upload",
    "json_depth",
]
