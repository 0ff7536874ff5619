"""Fixtures of the planner tests: a small tower built once per module."""

from __future__ import annotations

import functools
from pathlib import Path

import pytest
from helpers import box

from planner import Design, load_design


@functools.cache
def _tower(root: Path) -> Design:
    return load_design(root)


@pytest.fixture(scope="module")
def tower(tmp_path_factory: pytest.TempPathFactory) -> Design:
    """Two columns of blocks: a (ground) ← b ← c, and d (ground) beside them."""
    import json

    from helpers import obj_bytes

    root = tmp_path_factory.mktemp("tower")
    (root / "meshes").mkdir()
    meshes = {
        "a": box((0.6, 0.4, 0.3), (0, 0, 0.15)),
        "b": box((0.6, 0.4, 0.3), (0, 0, 0.45)),
        "c": box((0.6, 0.4, 0.3), (0, 0, 0.75)),
        "d": box((0.6, 0.4, 0.3), (1.5, 0, 0.15)),
    }
    for k, m in meshes.items():
        (root / "meshes" / f"{k}.obj").write_bytes(obj_bytes(m))
    doc = {
        "name": "tower",
        "material": "stone",
        "site": {"ground_z": 0},
        "elements": [{"id": k, "mesh": f"meshes/{k}.obj"} for k in meshes],
    }
    (root / "design.json").write_text(json.dumps(doc))
    return _tower(root)
