"""The animated glTF against the plan: each element's node where the plan puts the element.

Read with pygltflib only (the file as any viewer sees it, not the exporter's own tracks):
each placed element's node, found by its ``extras.element``, is evaluated at the replay's
states — translation linear between keyframes, rotation by slerp, as glTF 2.0 says — and
its box's corners compared with the plan's pose of the element at that instant.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pygltflib as g
from numpy.typing import NDArray

from planner.verify.motion import quat_matrix

Array = NDArray[np.float64]
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


@dataclass(frozen=True)
class Track:
    """One node's pose over time: keyframes of translation and rotation (either may be
    missing: then the node's rest value holds)."""

    rest_t: Array
    rest_q: Array
    t_times: Array | None
    t_values: Array | None
    r_times: Array | None
    r_values: Array | None

    def at(self, t: Array) -> Array:
        """(N, 4, 4) poses at times ``t`` (N,); clamped before the first and after the last
        keyframe."""
        n = len(t)
        T = np.repeat(np.eye(4)[None], n, axis=0)
        if self.t_times is not None and self.t_values is not None:
            T[:, :3, 3] = np.stack(
                [np.interp(t, self.t_times, self.t_values[:, i]) for i in range(3)], axis=1
            )
        else:
            T[:, :3, 3] = self.rest_t
        if self.r_times is not None and self.r_values is not None:
            q = _slerp(self.r_times, self.r_values, t)
        else:
            q = np.repeat(self.rest_q[None], n, axis=0)
        T[:, :3, :3] = np.stack([quat_matrix([x[3], x[0], x[1], x[2]]) for x in q])
        return T


def _slerp(times: Array, values: Array, t: Array) -> Array:
    """(N, 4) xyzw quaternions at ``t`` by spherical interpolation between keyframes."""
    if len(times) == 1:
        return np.repeat(values[:1], len(t), axis=0)
    i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    span = np.maximum(times[i + 1] - times[i], 1e-12)
    s = np.clip((t - times[i]) / span, 0.0, 1.0)[:, None]
    a, b = values[i], values[i + 1]
    dot = np.sum(a * b, axis=1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.sin(theta)
    small = sin < 1e-6
    wa = np.where(small, 1 - s, np.sin((1 - s) * theta) / np.where(small, 1.0, sin))
    wb = np.where(small, s, np.sin(s * theta) / np.where(small, 1.0, sin))
    q: Array = wa * a + wb * b
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _accessor(doc: g.GLTF2, blob: bytes, index: int) -> Array:
    acc = doc.accessors[index]
    if acc.bufferView is None or acc.componentType != g.FLOAT:
        raise ValueError(f"accessor {index} holds no float data")
    view = doc.bufferViews[acc.bufferView]
    width = _WIDTH[str(acc.type)]
    stride = view.byteStride or 4 * width
    start = (view.byteOffset or 0) + (acc.byteOffset or 0)
    if stride == 4 * width:
        arr = np.frombuffer(blob, "<f4", acc.count * width, start).reshape(acc.count, width)
    else:
        arr = np.stack(
            [np.frombuffer(blob, "<f4", width, start + k * stride) for k in range(acc.count)]
        )
    return arr.astype(float)


def load_gltf(source: str | Path | g.GLTF2) -> g.GLTF2:
    """A glTF document with its buffer as a binary blob (``.glb``, or ``.gltf`` with an
    embedded buffer)."""
    doc = source if isinstance(source, g.GLTF2) else g.GLTF2().load(str(source))
    if doc is None:
        raise ValueError(f"{source} is not a glTF file")
    if doc.binary_blob() is None:
        doc.convert_buffers(g.BufferFormat.BINARYBLOB)
    return doc


def element_tracks(doc: g.GLTF2) -> dict[str, Track]:
    """Element id → its node's track, for every node whose extras name an element.

    Poses are in the nodes' parent frame: the exporter hangs every element from one root that
    turns the plan's z-up world into glTF's y-up, so that frame is the plan's world."""
    blob = doc.binary_blob() or b""
    channels: dict[int, dict[str, tuple[Array, Array]]] = {}
    for anim in doc.animations:
        for ch in anim.channels:
            if ch.target is None or ch.target.node is None:
                continue
            sampler = anim.samplers[ch.sampler]
            times = _accessor(doc, blob, sampler.input)[:, 0]
            values = _accessor(doc, blob, sampler.output)
            channels.setdefault(ch.target.node, {})[str(ch.target.path)] = (times, values)
    out = {}
    for i, node in enumerate(doc.nodes):
        extras: Any = node.extras or {}
        eid = extras.get("element") if isinstance(extras, dict) else None
        if eid is None:
            continue
        ch = channels.get(i, {})
        tr, rot = ch.get("translation"), ch.get("rotation")
        out[str(eid)] = Track(
            np.asarray(node.translation or [0.0, 0.0, 0.0], dtype=float),
            np.asarray(node.rotation or [0.0, 0.0, 0.0, 1.0], dtype=float),
            tr[0] if tr else None,
            tr[1] if tr else None,
            rot[0] if rot else None,
            rot[1] if rot else None,
        )
    return out


def corner_error(corners: Array, Ta: Array, Tb: Array) -> Array:
    """(N,) largest distance (m) between the box corners (8, 3) under poses Ta and Tb."""
    A = np.einsum("nij,kj->nki", Ta[:, :3, :3], corners) + Ta[:, None, :3, 3]
    B = np.einsum("nij,kj->nki", Tb[:, :3, :3], corners) + Tb[:, None, :3, 3]
    out: Array = np.linalg.norm(A - B, axis=2).max(axis=1)
    return out
