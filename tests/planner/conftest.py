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


#: The walls of the :func:`well` fixture.
WALLS = frozenset({"wall_n", "wall_s", "wall_e", "wall_w"})


@pytest.fixture(scope="module")
def well(tmp_path_factory: pytest.TempPathFactory) -> Design:
    """A 0.4 m block on the ground in a well 0.6 m wide and deep (four walls 0.1 m from it), a
    lid on the walls above it, and a free block far off."""
    meshes = {
        "block": box((0.4, 0.4, 0.4), (0.0, 0.0, 0.2)),
        "wall_n": box((1.0, 0.2, 0.6), (0.0, 0.4, 0.3)),
        "wall_s": box((1.0, 0.2, 0.6), (0.0, -0.4, 0.3)),
        "wall_e": box((0.2, 0.6, 0.6), (0.4, 0.0, 0.3)),
        "wall_w": box((0.2, 0.6, 0.6), (-0.4, 0.0, 0.3)),
        "lid": box((1.0, 1.0, 0.1), (0.0, 0.0, 0.65)),
        "far": box((0.4, 0.4, 0.4), (3.0, 0.0, 0.2)),
    }
    from tests.planner.bounds.conftest import write_bundle

    root: Path = tmp_path_factory.mktemp("well")
    return write_bundle(root, meshes, {"block", "far", *WALLS})


@pytest.fixture(scope="module")
def tube(tmp_path_factory: pytest.TempPathFactory) -> Design:
    """Two 0.4 m blocks at the two closed ends of a tube 0.6 m square inside (0.1 m to
    spare round them), each reached only along the tube, through the other's place."""
    meshes = {
        "a": box((0.4, 0.4, 0.4), (0.0, 0.0, 0.2)),
        "b": box((0.4, 0.4, 0.4), (0.6, 0.0, 0.2)),
        "side_n": box((1.6, 0.2, 0.5), (0.3, 0.4, 0.25)),
        "side_s": box((1.6, 0.2, 0.5), (0.3, -0.4, 0.25)),
        "end_w": box((0.2, 0.6, 0.5), (-0.4, 0.0, 0.25)),
        "end_e": box((0.2, 0.6, 0.5), (1.0, 0.0, 0.25)),
        "roof": box((1.6, 1.0, 0.1), (0.3, 0.0, 0.55)),
        "far": box((0.4, 0.4, 0.4), (3.0, 0.0, 0.2)),
    }
    from tests.planner.bounds.conftest import write_bundle

    root: Path = tmp_path_factory.mktemp("tube")
    return write_bundle(root, meshes, set(meshes) - {"roof"})


def write_frame(root: Path, fenced: bool) -> Path:
    """A bundle folder: two posts and a lintel; ``fenced``: a keep-out zone (a scaffold)
    where the lintel goes."""
    import json

    from helpers import obj_bytes

    (root / "meshes").mkdir(parents=True)
    meshes = {
        "post-a": box((0.3, 0.3, 2.0), (-1.0, 0, 1.0)),
        "post-b": box((0.3, 0.3, 2.0), (1.0, 0, 1.0)),
        "lintel": box((2.6, 0.3, 0.3), (0, 0, 2.15)),
    }
    for k, m in meshes.items():
        (root / "meshes" / f"{k}.obj").write_bytes(obj_bytes(m))
    site: dict = {"ground_z": 0}
    if fenced:
        site["keep_out"] = [{"name": "scaffold", "min": [-0.5, -0.5, 1.9], "max": [0.5, 0.5, 3]}]
    doc = {
        "name": "frame",
        "material": "stone",
        "site": site,
        "elements": [{"id": k, "mesh": f"meshes/{k}.obj"} for k in meshes],
    }
    (root / "design.json").write_text(json.dumps(doc))
    return root
