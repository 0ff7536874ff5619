"""Collision shapes of a robot body, and the capsules that cover them for the NLP (§III-A).

The exact shape (box, sphere, capsule, cylinder) goes to coal; the trajectory optimiser sees
each shape as a few capsules that *contain* it, so a capsule set kept clear of an obstacle
keeps the shape clear too (the conservative direction; coal re-checks the exact shape).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
ShapeKind = Literal["box", "sphere", "capsule", "cylinder", "convex"]

#: A box is covered by at most this many capsules side by side: beyond four the NLP grows
#: faster than the shape gets tighter.
MAX_BOX_CAPSULES = 4


@dataclass(frozen=True, eq=False)
class Shape:
    """One collision shape on a robot body.

    Attributes:
        name: unique within the robot.
        kind: ``box``, ``sphere``, ``capsule`` or ``cylinder``.
        link: body index: 0 is the fixed base, ``i`` the body moved by the robot's joint ``i-1``.
        T_link_shape: (4, 4) shape frame in the body frame.
        dims: (3,) box edge lengths; (radius, length, 0) for capsules and cylinders;
            (radius, 0, 0) for spheres; the extent of the points for convex shapes.
        points: (n, 3) the points of a convex shape in the shape frame (empty otherwise).
    """

    name: str
    kind: ShapeKind
    link: int
    T_link_shape: Array
    dims: Array
    points: Array = field(default_factory=lambda: np.zeros((0, 3)))

    def covering_capsules(self) -> tuple[Array, Array]:
        """Capsules containing the shape, in the body frame.

        Returns:
            segments: (m, 2, 3) end points of each capsule's axis in the body frame.
            radii: (m,) capsule radii.
        """
        if self.kind == "convex":
            segs, radii = _points_capsule(self.points)
        else:
            segs, radii = _local_capsules(self.kind, self.dims)
        R, p = self.T_link_shape[:3, :3], self.T_link_shape[:3, 3]
        return segs @ R.T + p, radii


def _points_capsule(points: Array) -> tuple[Array, Array]:
    """One capsule around points: along their principal axis, through their centroid."""
    c = points.mean(axis=0)
    _, _, Vt = np.linalg.svd(points - c)
    axis = Vt[0]
    t = (points - c) @ axis
    a, b = c + t.min() * axis, c + t.max() * axis
    radial = (points - c) - np.outer(t, axis)
    return np.array([[a, b]]), np.array([float(np.linalg.norm(radial, axis=1).max())])


def _local_capsules(kind: ShapeKind, dims: Array) -> tuple[Array, Array]:
    if kind == "sphere":
        return np.zeros((1, 2, 3)), np.array([dims[0]])
    if kind in ("capsule", "cylinder"):
        # A cylinder's rim lies on the capsule of the same radius and length: it contains it.
        h = dims[1] / 2
        return np.array([[[0.0, 0.0, -h], [0.0, 0.0, h]]]), np.array([dims[0]])
    order = np.argsort(dims)[::-1]
    ia, ib, ic = (int(i) for i in order)
    a, b, c = dims[ia], dims[ib], dims[ic]
    m = int(min(MAX_BOX_CAPSULES, max(1, math.ceil(b / max(c, 1e-9) - 1e-9))))
    width = b / m
    radius = 0.5 * math.hypot(width, c)
    segs = np.zeros((m, 2, 3))
    for k in range(m):
        off = -b / 2 + (k + 0.5) * width
        segs[k, :, ib] = off
        segs[k, 0, ia] = -a / 2
        segs[k, 1, ia] = a / 2
    return segs, np.full(m, radius)
