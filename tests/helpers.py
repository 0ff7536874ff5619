"""Helpers shared by the tests: paths of the real designs, meshes, bundles, a live server."""

from __future__ import annotations

import io
import json
import os
import socket
import stat
import threading
import time
import zipfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Self

import httpx
import trimesh

REPO = Path(__file__).resolve().parents[1]
#: The real designs, in ``shared/designs`` beside the checkout (or beside a folder above it, as
#: for a git worktree in ``wt/<name>``); ``MONTAGE_SHARED_DESIGNS`` names another folder.
SHARED_DESIGNS = Path(
    os.environ.get("MONTAGE_SHARED_DESIGNS")
    or next(
        (p / "shared" / "designs" for p in REPO.parents if (p / "shared" / "designs").is_dir()),
        REPO.parent / "shared" / "designs",
    )
)


def obj_bytes(mesh: trimesh.Trimesh) -> bytes:
    """A mesh as OBJ text."""
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in mesh.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    return ("\n".join(lines) + "\n").encode()


def box(size: Sequence[float], center: Sequence[float] = (0, 0, 0)) -> trimesh.Trimesh:
    """A box mesh of ``size`` centred at ``center`` (world coordinates)."""
    m = trimesh.creation.box(extents=size)
    m.apply_translation(center)
    return m


def zip_folder(folder: Path, out: Path) -> Path:
    """Zip a bundle folder (paths relative to it)."""
    with zipfile.ZipFile(out, "w") as zf:
        for p in sorted(folder.rglob("*")):
            if p.is_file():
                zf.write(p, p.relative_to(folder).as_posix())
    return out


def zip_bytes(entries: dict[str, bytes], links: dict[str, str] | None = None) -> bytes:
    """A ZIP of these entries (and symlink entries)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in entries.items():
            zf.writestr(name, data)
        for name, target in (links or {}).items():
            info = zipfile.ZipInfo(name)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            zf.writestr(info, target)
    return buf.getvalue()


def bundle(
    meshes: dict[str, Any],
    elements: list[dict[str, Any]] | None = None,
    raw: dict[str, bytes] | None = None,
    **fields: Any,
) -> bytes:
    """A ``montage.design/1`` ZIP: ``meshes`` (id -> trimesh) in world coordinates.

    ``elements`` replaces the generated element entries, ``raw`` adds files, ``fields`` are
    further fields of ``design.json`` (its ``name`` is ``test`` unless given).
    """
    files = {f"meshes/{eid}.obj": obj_bytes(mesh) for eid, mesh in meshes.items()}
    files.update(raw or {})
    entries = elements or [{"id": eid, "mesh": f"meshes/{eid}.obj"} for eid in meshes]
    doc = {
        "format": "montage.design/1",
        "name": fields.pop("name", "test"),
        "elements": entries,
        **fields,
    }
    files["design.json"] = json.dumps(doc).encode()
    return zip_bytes(files)


def wait_for(predicate: Callable[[], Any], timeout: float = 30, interval: float = 0.05) -> Any:
    """Poll ``predicate()`` until it is truthy and return its value: as soon as the condition
    holds, at most ``timeout`` seconds (then ``TimeoutError``). The one place the tests wait:
    none sleeps a fixed time for something to happen."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            name = getattr(predicate, "__name__", repr(predicate))
            raise TimeoutError(f"{name} did not hold within {timeout} s (last: {value!r})")
        time.sleep(interval)


class LiveUvicorn:
    """An ASGI app on a real uvicorn in a thread of the test process, on a free loopback
    port; ``config`` adds options of ``uvicorn.Config``."""

    def __init__(self, app: Any, join_seconds: float = 15, **config: Any) -> None:
        import uvicorn

        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.url = f"http://127.0.0.1:{self.port}"
        self.app = app
        self.join_seconds = join_seconds
        # Idle connections are kept for two minutes: with uvicorn's 5 s a loaded machine saw
        # the server close a pooled connection as the client reused it ("Server disconnected
        # without sending a response").
        options = {
            "log_level": "warning",
            "lifespan": "on",
            "timeout_graceful_shutdown": 2,
            "timeout_keep_alive": 120,
            **config,
        }
        self.server = uvicorn.Server(uvicorn.Config(app, **options))
        self.thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True
        )

    def __enter__(self) -> Self:
        self.thread.start()

        def started() -> bool:
            if not self.thread.is_alive():
                raise RuntimeError("uvicorn did not start")
            return bool(self.server.started)

        try:
            wait_for(started, timeout=30, interval=0.02)
        except TimeoutError:
            raise RuntimeError("uvicorn did not start") from None
        return self

    def __exit__(self, *exc: object) -> None:
        self.server.should_exit = True
        self.thread.join(self.join_seconds)
        self.sock.close()

    def client(self, token: str | None = None, timeout: float = 60) -> httpx.Client:
        """An httpx client of this server (with a bearer token when given)."""
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return httpx.Client(base_url=self.url, headers=headers, timeout=timeout)
