"""The whole construction as an animated glTF 2.0: every element and robot shape, moving.

Every element and every collision shape of every agent is one node under a root node that
turns the plan's z-up world into glTF's y-up. One animation, ``construction``, as long as
the plan (the sum of its step durations), drives each moving body — each placed element and
each shape on a moving link — with one translation and one rotation channel (glTF targets one
property per channel), sampled as :mod:`planner.export.timeline` says. An element not yet
delivered is hidden by a step scale channel (scale 0 until its step starts). Elements the plan
does not place stand at their targets in translucent red, without channels. At rest (in a
viewer that does not play the animation) the building stands finished. Elements are
coloured by order as in Fig. 4 of the paper (dark first, light last).

Written with pygltflib: ``.glb`` (binary) or ``.gltf`` (JSON with the buffer as a data URI),
so the file is one self-contained download that any glTF viewer opens.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pygltflib as g
import trimesh
from numpy.typing import NDArray

from planner.design import Design
from planner.export.colours import NOT_PLACED_RGBA, ROBOT_RGBA, order_colours
from planner.export.timeline import (
    MAX_SAMPLE_DT,
    BodyTrack,
    element_tracks,
    plan_fleet,
    robot_tracks,
    total_duration,
)
from planner.geometry import T_ZUP_YUP, matrix_to_quat
from planner.plan import Plan
from planner.robots.shapes import Shape

Array = NDArray[np.float64]

#: Name of the one animation.
ANIMATION = "construction"
#: Segments around a capsule, cylinder or sphere: round enough to read, a few hundred faces.
ROUND_SECTIONS = 16


def _xyzw(R: Array) -> list[float]:
    w, x, y, z = matrix_to_quat(R)
    return [float(x), float(y), float(z), float(w)]


def shape_mesh(shape: Shape) -> trimesh.Trimesh:
    """A triangle mesh of a collision shape in its own frame (capsule and cylinder along z;
    a convex shape is the hull of its points)."""
    r, length = float(shape.dims[0]), float(shape.dims[1])
    if shape.kind == "convex":
        hull: trimesh.Trimesh = trimesh.convex.convex_hull(shape.points)
        return hull
    if shape.kind == "box":
        return trimesh.creation.box(extents=shape.dims)
    if shape.kind == "sphere":
        return trimesh.creation.icosphere(subdivisions=2, radius=r)
    if shape.kind == "capsule":
        return trimesh.creation.capsule(
            height=length, radius=r, count=[ROUND_SECTIONS, ROUND_SECTIONS]
        )
    return trimesh.creation.cylinder(radius=r, height=length, sections=ROUND_SECTIONS)


class _Builder:
    """Appends arrays to one binary buffer and declares their views and accessors."""

    def __init__(self) -> None:
        self.gltf = g.GLTF2(asset=g.Asset(generator="montage", version="2.0"))
        self.blob = bytearray()

    def accessor(
        self,
        data: NDArray[Any],
        kind: str,
        target: int | None = None,
        bounds: bool = False,
    ) -> int:
        arr = np.ascontiguousarray(data)
        component = g.UNSIGNED_INT if arr.dtype == np.uint32 else g.FLOAT
        while len(self.blob) % 4:
            self.blob.append(0)
        offset = len(self.blob)
        self.blob.extend(arr.tobytes())
        self.gltf.bufferViews.append(
            g.BufferView(buffer=0, byteOffset=offset, byteLength=arr.nbytes, target=target)
        )
        flat = arr.reshape(len(arr), -1)
        acc = g.Accessor(
            bufferView=len(self.gltf.bufferViews) - 1,
            componentType=component,
            count=len(arr),
            type=kind,
        )
        if bounds:
            acc.min = [float(v) for v in flat.min(axis=0)]
            acc.max = [float(v) for v in flat.max(axis=0)]
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1

    def material(self, name: str, rgba: tuple[float, ...] | Array) -> int:
        colour = [float(c) for c in rgba]
        self.gltf.materials.append(
            g.Material(
                name=name,
                pbrMetallicRoughness=g.PbrMetallicRoughness(
                    baseColorFactor=colour, metallicFactor=0.0, roughnessFactor=0.8
                ),
                alphaMode=g.BLEND if colour[3] < 1.0 else g.OPAQUE,
                doubleSided=True,
            )
        )
        return len(self.gltf.materials) - 1

    def mesh(self, name: str, vertices: Array, faces: NDArray[Any], material: int) -> int:
        pos = self.accessor(vertices.astype(np.float32), g.VEC3, g.ARRAY_BUFFER, bounds=True)
        idx = self.accessor(
            faces.astype(np.uint32).reshape(-1), g.SCALAR, g.ELEMENT_ARRAY_BUFFER, bounds=True
        )
        prim = g.Primitive(attributes=g.Attributes(POSITION=pos), indices=idx, material=material)
        self.gltf.meshes.append(g.Mesh(name=name, primitives=[prim]))
        return len(self.gltf.meshes) - 1

    def node(self, name: str, mesh: int | None, T: Array, extras: dict[str, Any]) -> int:
        self.gltf.nodes.append(
            g.Node(
                name=name,
                mesh=mesh,
                translation=[float(v) for v in T[:3, 3]],
                rotation=_xyzw(T[:3, :3]),
                extras=extras,
            )
        )
        return len(self.gltf.nodes) - 1

    def finish(self) -> g.GLTF2:
        self.gltf.buffers.append(g.Buffer(byteLength=len(self.blob)))
        self.gltf.set_binary_blob(bytes(self.blob))
        return self.gltf


def _quaternions(T: Array) -> Array:
    """(n, 4) xyzw of (n, 4, 4) poses, each on the side of the previous (no long way round)."""
    q = np.array([_xyzw(R) for R in T[:, :3, :3]])
    for i in range(1, len(q)):
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    return q


def _animate(b: _Builder, anim: g.Animation, node: int, track: BodyTrack, times: int) -> None:
    paths = [
        (g.TRANSLATION, g.VEC3, track.T_world_body[:, :3, 3]),
        (g.ROTATION, g.VEC4, _quaternions(track.T_world_body)),
    ]
    for path, kind, values in paths:
        out = b.accessor(values.astype(np.float32), kind)
        anim.samplers.append(
            g.AnimationSampler(input=times, output=out, interpolation=g.ANIM_LINEAR)
        )
        anim.channels.append(
            g.AnimationChannel(
                sampler=len(anim.samplers) - 1,
                target=g.AnimationChannelTarget(node=node, path=path),
            )
        )
    if track.t_appear > 0:
        t_in = b.accessor(np.array([0.0, track.t_appear], np.float32), g.SCALAR, bounds=True)
        s_out = b.accessor(np.array([[0.0] * 3, [1.0] * 3], np.float32), g.VEC3)
        anim.samplers.append(
            g.AnimationSampler(input=t_in, output=s_out, interpolation=g.ANIM_STEP)
        )
        anim.channels.append(
            g.AnimationChannel(
                sampler=len(anim.samplers) - 1,
                target=g.AnimationChannelTarget(node=node, path=g.SCALE),
            )
        )


def construction_gltf(plan: Plan, design: Design, *, max_dt: float = MAX_SAMPLE_DT) -> g.GLTF2:
    """The plan's construction as a glTF document (buffer attached as its binary blob)."""
    fleet = plan_fleet(plan, design)
    b = _Builder()
    anim = g.Animation(name=ANIMATION, extras={"duration_s": total_duration(plan)})
    children: list[int] = []
    colours = order_colours(len(plan.steps))
    rank = {s.element: k for k, s in enumerate(sorted(plan.steps, key=lambda s: s.order))}
    elements = {t.element: t for t in element_tracks(plan, design, fleet, max_dt)}
    times: dict[int, int] = {}

    def input_times(track: BodyTrack) -> int:
        # Robot tracks share one time accessor; each element has its own.
        key = id(track.t)
        if key not in times:
            times[key] = b.accessor(track.t.astype(np.float32), g.SCALAR, bounds=True)
        return times[key]

    for e in design.elements:
        track = elements.get(e.id)
        if track is None:
            mat = b.material(f"{e.id} (not placed)", NOT_PLACED_RGBA)
        else:
            mat = b.material(f"order {track.order}", colours[rank[e.id]])
        mesh = b.mesh(e.id, e.vertices, e.faces, mat)
        extras = {"element": e.id, "placed": track is not None}
        if track is None:
            children.append(b.node(f"element {e.id} (not placed)", mesh, e.T_world_element, extras))
            continue
        extras["order"] = track.order
        # At rest (a viewer that does not play, trimesh) the building stands finished.
        node = b.node(track.name, mesh, e.T_world_element, extras)
        _animate(b, anim, node, track, input_times(track))
        children.append(node)

    roles = {r.name: r.role for r in fleet.robots}
    robot_materials = {
        name: b.material(name, ROBOT_RGBA.get(role, (0.5, 0.5, 0.5, 1.0)))
        for name, role in roles.items()
    }
    for track in robot_tracks(plan, fleet, max_dt):
        assert track.shape is not None and track.robot is not None
        m = shape_mesh(track.shape)
        mesh = b.mesh(track.name, m.vertices, m.faces, robot_materials[track.robot])
        extras = {"robot": track.robot, "shape": track.shape.name}
        node = b.node(track.name, mesh, track.T_world_body[0], extras)
        if track.shape.link != 0 and plan.steps:
            _animate(b, anim, node, track, input_times(track))
        children.append(node)

    b.gltf.nodes.append(
        g.Node(name="site (z up)", children=children, rotation=_xyzw(T_ZUP_YUP[:3, :3].T))
    )
    b.gltf.scenes.append(g.Scene(name=plan.design_name, nodes=[len(b.gltf.nodes) - 1]))
    b.gltf.scene = 0
    if anim.channels:
        b.gltf.animations.append(anim)
    return b.finish()


def gltf_bytes(plan: Plan, design: Design, *, binary: bool = True) -> bytes:
    """The construction as ``.glb`` bytes, or as ``.gltf`` JSON with an embedded buffer."""
    doc = construction_gltf(plan, design)
    if binary:
        out: bytes = b"".join(doc.save_to_bytes())
        return out
    doc.convert_buffers(g.BufferFormat.DATAURI)
    return doc.to_json(separators=(",", ":")).encode()


def write_gltf(plan: Plan, design: Design, path: str | Path) -> Path:
    """Write the construction to ``path``: binary for ``.glb``, embedded JSON otherwise."""
    out = Path(path)
    out.write_bytes(gltf_bytes(plan, design, binary=out.suffix.lower() == ".glb"))
    return out
