"""The animated glTF of a real plan loads back: one translation and one rotation channel per
moving body, as long as the plan, every part ending at its target."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pygltflib
import pytest
import trimesh
from numpy.typing import NDArray

from planner.design import Design
from planner.export import gltf_bytes, plan_fleet, total_duration, write_gltf
from planner.geometry import T_ZUP_YUP, quat_to_matrix
from planner.plan import Plan

COMPONENTS = {pygltflib.FLOAT: np.float32, pygltflib.UNSIGNED_INT: np.uint32}
WIDTH = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}


@pytest.fixture(scope="module")
def glb(tower_plan: Plan, tower: Design, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tower's construction as a binary glTF file."""
    return write_gltf(tower_plan, tower, tmp_path_factory.mktemp("gltf") / "tower.glb")


@pytest.fixture(scope="module")
def doc(glb: Path) -> pygltflib.GLTF2:
    """The file read back by pygltflib."""
    return pygltflib.GLTF2().load(str(glb))


def _read(doc: pygltflib.GLTF2, index: int) -> NDArray[np.float64]:
    acc = doc.accessors[index]
    view = doc.bufferViews[acc.bufferView]
    raw = doc.binary_blob()[view.byteOffset : view.byteOffset + view.byteLength]
    data = np.frombuffer(raw, dtype=COMPONENTS[acc.componentType]).astype(float)
    return data.reshape(acc.count, WIDTH[acc.type]) if WIDTH[acc.type] > 1 else data


def _moving(plan: Plan, design: Design) -> set[str]:
    fleet = plan_fleet(plan, design)
    robots = {f"{r.name}/{s.name}" for r in fleet.robots for s in r.shapes if s.link != 0}
    return {f"element {s.element}" for s in plan.steps} | robots


def test_one_channel_per_moving_body_and_path(
    doc: pygltflib.GLTF2, tower_plan: Plan, tower: Design
) -> None:
    assert len(doc.animations) == 1
    anim = doc.animations[0]
    names = [n.name for n in doc.nodes]
    moving = _moving(tower_plan, tower)
    for path in ("translation", "rotation"):
        targets = Counter(names[c.target.node] for c in anim.channels if c.target.path == path)
        assert set(targets) == moving, path
        assert set(targets.values()) == {1}, path
    # Every element and every robot shape is a node, moving or not.
    fleet = plan_fleet(tower_plan, tower)
    shapes = {f"{r.name}/{s.name}" for r in fleet.robots for s in r.shapes}
    assert {f"element {e.id}" for e in tower.elements} | shapes <= set(names)


def test_duration_is_the_plans(doc: pygltflib.GLTF2, tower_plan: Plan) -> None:
    anim = doc.animations[0]
    ends = [doc.accessors[s.input].max[0] for s in anim.samplers]
    expected = sum(s.duration for s in tower_plan.steps)
    assert max(ends) == pytest.approx(expected, abs=1e-3)
    assert total_duration(tower_plan) == pytest.approx(expected)
    assert anim.extras["duration_s"] == pytest.approx(expected)


def test_parts_wait_unseen_and_end_at_their_targets(
    doc: pygltflib.GLTF2, tower_plan: Plan, tower: Design
) -> None:
    anim = doc.animations[0]
    by_node = {
        (doc.nodes[c.target.node].name, c.target.path): anim.samplers[c.sampler]
        for c in anim.channels
    }
    T_site = np.eye(4)
    T_site[:3, :3] = T_ZUP_YUP[:3, :3].T  # the root node turns z-up into y-up
    for step in tower_plan.steps:
        name = f"element {step.element}"
        p = _read(doc, by_node[(name, "translation")].output)
        q = _read(doc, by_node[(name, "rotation")].output)[-1]
        T_end = np.eye(4)
        T_end[:3, :3] = quat_to_matrix([q[3], q[0], q[1], q[2]])
        T_end[:3, 3] = p[-1]
        target = tower.element(step.element).T_world_element
        assert np.allclose(T_end, target, atol=1e-4), name
        scale = by_node.get((name, "scale"))
        if step.order > 0:
            assert scale is not None and scale.interpolation == "STEP"
            assert _read(doc, scale.output)[0].tolist() == [0.0, 0.0, 0.0]
    assert doc.nodes[doc.scenes[0].nodes[0]].rotation == pytest.approx(
        [-np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)]
    )
    assert T_site[1, 2] == 1.0  # world z is glTF's y


def test_trimesh_loads_every_body(glb: Path, tower_plan: Plan, tower: Design) -> None:
    scene = trimesh.load(str(glb))
    assert isinstance(scene, trimesh.Scene)
    fleet = plan_fleet(tower_plan, tower)
    assert len(scene.geometry) == len(tower.elements) + sum(len(r.shapes) for r in fleet.robots)


def test_gltf_json_embeds_its_buffer(tower_plan: Plan, tower: Design, tmp_path: Path) -> None:
    data = gltf_bytes(tower_plan, tower, binary=False)
    doc = json.loads(data)
    assert doc["asset"]["version"] == "2.0"
    assert doc["buffers"][0]["uri"].startswith("data:application/octet-stream;base64,")
    path = tmp_path / "tower.gltf"
    path.write_bytes(data)
    back = pygltflib.GLTF2().load(str(path))
    assert len(back.animations[0].channels) == len(doc["animations"][0]["channels"])


@pytest.mark.parametrize("kind", ["box", "sphere", "capsule", "cylinder", "convex"])
def test_every_shape_kind_has_a_mesh(kind: str) -> None:
    from planner.export.gltf import shape_mesh
    from planner.robots.shapes import Shape

    points = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], dtype=float)
    dims = {"box": [1.0, 0.5, 0.25], "sphere": [0.3, 0, 0], "convex": [1.0, 1.0, 1.0]}
    shape = Shape(
        name=kind,
        kind=kind,  # type: ignore[arg-type]
        link=1,
        T_link_shape=np.eye(4),
        dims=np.array(dims.get(kind, [0.2, 1.0, 0.0])),
        points=points if kind == "convex" else np.zeros((0, 3)),
    )
    mesh = shape_mesh(shape)
    assert mesh.is_watertight and mesh.volume > 0
    if kind == "convex":
        assert np.allclose(mesh.bounds, [[0, 0, 0], [1, 1, 1]])
