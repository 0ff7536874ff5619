"""Collision shapes of a robot body, and the capsules that cover them for the NLP (§III-A).

The exact shape (box, sphere, capsule, cylinder) goes to coal; the trajectory optimiser sees
each shape as a few capsules that *contain* it, so a capsule set kept clear of an obstacle
keeps the shape clear too (the conservative direction; coal re-checks the exact shape).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
ShapeKind = Literal["box", "sphere", "capsule", "cylinder"]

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
            (radius, 0, 0) for spheres.
    """

    name: str
    kind: ShapeKind
    link: int
    T_link_shape: Array
    dims: Array

    def covering_capsules(self) -> tuple[Array, Array]:
        """Capsules containing the shape, in the body frame.

        Returns:
            segments: (m, 2, 3) end points of each capsule's axis in the body frame.
            radii: (m,) capsule radii.
        """
        segs, radii = _local_capsules(self.kind, self.dims)
        R, p = self.T_link_shape[:3, :3], self.T_link_shape[:3, 3]
        return segs @ R.T + p, radii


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
