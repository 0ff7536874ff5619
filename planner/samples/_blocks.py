"""Shared geometry of the masonry samples: hexahedral blocks, ring blocks and running bond."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from typing import TypeVar

import numpy as np
import trimesh
from numpy.typing import NDArray

Array = NDArray[np.float64]

J = TypeVar("J")
L = TypeVar("L")

#: Triangles of a hexahedron whose corners 0–3 are one face and 4 + i is across from i;
#: orientation is fixed afterwards by the sign of the volume.
_HEX_FACES = np.array(
    [
        [0, 2, 1], [0, 3, 2],  # first face
        [4, 5, 6], [4, 6, 7],  # opposite face
        [0, 1, 5], [0, 5, 4],
        [1, 2, 6], [1, 6, 5],
        [2, 3, 7], [2, 7, 6],
        [3, 0, 4], [3, 4, 7],
    ],
    dtype=np.int64,
)  # fmt: skip


def hexahedron(corners: Array) -> trimesh.Trimesh:
    """A closed, outward-oriented block from 8 corners (0–3 a face, 4 + i across from i).

    Every face of the blocks built here is planar, so a shared joint is one exact quad.
    """
    V = np.asarray(corners, dtype=float).reshape(8, 3)
    mesh = trimesh.Trimesh(V, _HEX_FACES.copy(), process=False)
    if mesh.volume < 0:
        mesh = trimesh.Trimesh(V, _HEX_FACES[:, ::-1].copy(), process=False)
    return mesh


def box(lo: Sequence[float], hi: Sequence[float]) -> trimesh.Trimesh:
    """An axis-aligned box between two corners."""
    x = (lo[0], hi[0], hi[0], lo[0])
    y = (lo[1], lo[1], hi[1], hi[1])
    corners = [[x[i], y[i], z] for z in (lo[2], hi[2]) for i in range(4)]
    return hexahedron(np.array(corners))


def ring_block(
    point: Callable[[float, J, L], Sequence[float]],
    radii: tuple[float, float],
    joints: tuple[J, J],
    levels: tuple[L, L],
) -> trimesh.Trimesh:
    """A voussoir of a ring or course: between two radii and two radial joints, swept
    from one level to the next.

    Args:
        point: ``point(r, joint, level)``, the corner at radius ``r`` on ``joint`` at ``level``.
        radii: intrados and extrados radius.
        joints: the two radial joints (an angle, or whatever ``point`` takes).
        levels: the two levels the block lies between (a bed elevation, a position on the
            axis, ...); the first one holds corners 0–3.
    """
    (r_in, r_out), (j0, j1) = radii, joints
    quad = ((r_in, j0), (r_out, j0), (r_out, j1), (r_in, j1))
    return hexahedron(np.array([point(r, j, level) for level in levels for r, j in quad]))


def running_bond(blocks: int, course: int, length: float) -> list[tuple[float, float]]:
    """Start and end of each block along a course of ``blocks`` full blocks' length.

    Even courses hold ``blocks`` full blocks; odd courses are offset by half a block, with
    a half block at each end, so head joints never line up between neighbouring courses.
    """
    if course % 2 == 0:
        return [(i * length, (i + 1) * length) for i in range(blocks)]
    cuts = [0.0] + [(i + 0.5) * length for i in range(blocks)] + [blocks * length]
    return list(itertools.pairwise(cuts))


def extents(meshes: Sequence[trimesh.Trimesh]) -> tuple[Array, Array]:
    """Lower and upper corner of the box around all meshes."""
    V = np.vstack([np.asarray(m.vertices) for m in meshes])
    return V.min(axis=0), V.max(axis=0)
