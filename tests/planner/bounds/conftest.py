"""Small designs for the bound tests: a two-course stack and a closed hut, built once."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import trimesh
from helpers import box, obj_bytes

import planner
from planner.design import Design
from planner.nlp.workspace import Workspace
from planner.robots import load_fleet
from planner.scene import Scene

SITE = {"ground_z": 0.0, "stock_area": {"center": [6.0, 0.0, 0.0], "size": [2.0, 2.0]}}


def write_bundle(root: Path, meshes: dict[str, trimesh.Trimesh], support: set[str]) -> Design:
    """A design bundle of world-frame meshes, loaded."""
    (root / "meshes").mkdir(parents=True, exist_ok=True)
    for eid, mesh in meshes.items():
        (root / "meshes" / f"{eid}.obj").write_bytes(obj_bytes(mesh))
    elements = [{"id": k, "mesh": f"meshes/{k}.obj", "support": k in support} for k in meshes]
    doc = {"format": "montage.design/1", "name": root.name, "elements": elements, "site": SITE}
    (root / "design.json").write_text(json.dumps(doc))
    return planner.load_design(root)


@pytest.fixture(scope="session")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Design:
    """Three 0.8 x 0.4 x 0.4 m blocks on the ground, two on top across the joints."""
    meshes = {f"b{i}": box((0.8, 0.4, 0.4), (0.8 * i, 0.0, 0.2)) for i in range(3)}
    meshes |= {f"t{i}": box((0.8, 0.4, 0.4), (0.4 + 0.8 * i, 0.0, 0.6)) for i in range(2)}
    return write_bundle(tmp_path_factory.mktemp("stack"), meshes, {"b0", "b1", "b2"})


@pytest.fixture(scope="session")
def stack_workspace(stack: Design) -> Workspace:
    """One workspace (compiled NLPs) for every test on the stack."""
    fleet = load_fleet(stack)
    return Workspace(stack, fleet, Scene(stack, fleet))


@pytest.fixture(scope="session")
def hut(tmp_path_factory: pytest.TempPathFactory) -> Design:
    """A 0.4 m block on the ground inside four walls and a roof (1.6 m inside, 1 m high)."""
    meshes = {
        "inner": box((0.4, 0.4, 0.4), (0.0, 0.0, 0.2)),
        "wall_n": box((2.0, 0.2, 1.0), (0.0, 0.9, 0.5)),
        "wall_s": box((2.0, 0.2, 1.0), (0.0, -0.9, 0.5)),
        "wall_e": box((0.2, 1.6, 1.0), (0.9, 0.0, 0.5)),
        "wall_w": box((0.2, 1.6, 1.0), (-0.9, 0.0, 0.5)),
        "roof": box((2.0, 2.0, 0.2), (0.0, 0.0, 1.1)),
    }
    return write_bundle(
        tmp_path_factory.mktemp("hut"), meshes, {"inner", "wall_n", "wall_s", "wall_e", "wall_w"}
    )
