"""Shared fixtures: small bundles built in each test."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import trimesh
from e2e.browser import CHROMIUM, CHROMIUM_ARGS
from helpers import box, obj_bytes

BundleMaker = Callable[..., Path]


@pytest.fixture
def make_bundle(tmp_path: Path) -> BundleMaker:
    """Write a bundle folder: ``make_bundle({"a": mesh, ...}, support={"a"}, **design_fields)``.

    Each mesh is written to ``meshes/<id>.obj`` in world coordinates (no pose); an
    ``elements`` override replaces the generated element entries, ``raw_files`` adds files.
    """
    counter = iter(range(10_000))

    def make(
        meshes: dict[str, trimesh.Trimesh],
        support: set[str] | None = None,
        elements: list[dict[str, Any]] | None = None,
        raw_files: dict[str, bytes] | None = None,
        **fields: Any,
    ) -> Path:
        root = tmp_path / f"bundle{next(counter)}"
        (root / "meshes").mkdir(parents=True)
        for eid, mesh in meshes.items():
            (root / "meshes" / f"{eid}.obj").write_bytes(obj_bytes(mesh))
        for name, data in (raw_files or {}).items():
            (root / name).parent.mkdir(parents=True, exist_ok=True)
            (root / name).write_bytes(data)
        entries = elements or [
            {"id": eid, "mesh": f"meshes/{eid}.obj", "support": eid in (support or set())}
            for eid in meshes
        ]
        doc = {"format": "montage.design/1", "name": "test", "elements": entries, **fields}
        (root / "design.json").write_text(json.dumps(doc))
        return root

    return make


@pytest.fixture
def stack() -> dict[str, trimesh.Trimesh]:
    """Two 1 m cubes, one on the other shifted by 0.2 m, standing on z = 0."""
    return {"base": box((1, 1, 1), (0, 0, 0.5)), "top": box((1, 1, 1), (0.2, 0, 1.5))}


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    """Headless Chromium from Debian, through Playwright: one for the whole run, shared by
    tests/e2e and tests/security (Playwright's sync API runs one event loop per thread, so a
    second one while the first is open fails)."""
    sync_api = pytest.importorskip("playwright.sync_api")
    if not CHROMIUM.exists() and not shutil.which("chromium"):
        pytest.skip("needs Debian's chromium (apt-get install chromium)")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(
            executable_path=str(CHROMIUM if CHROMIUM.exists() else shutil.which("chromium")),
            args=CHROMIUM_ARGS,
            headless=True,
        )
        yield b
        b.close()
