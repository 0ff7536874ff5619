"""Hollow timber cassettes: each cell thickened into a closed box with a closed cavity.

Every corner of the tessellation is offset once, for all the cells that share it, to a top
and a bottom point along one direction: the surface normal, turned horizontal towards the
ground, so the side face between two cells is the same quad in both meshes and the feet end
in faces lying in z = 0. A cassette is its top plate (a fan from the cell centre), bottom
plate and side faces, plus a cavity: the same box moved in by the plate thickness and
shrunk towards the centre so its walls are at least the rim thickness, with reversed faces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.samples.pavilion._shape import Array, ShellShape
from planner.samples.pavilion._tessellation import Tessellation

#: Below this height (m) the offset direction turns from the surface normal towards the
#: horizontal, reaching it at z = 0: the feet's end faces lie on the ground.
GROUND_BLEND = 1.5
#: The cavity never takes more than this fraction of a cell's width.
MAX_SHRINK = 0.6


@dataclass(frozen=True, eq=False)
class Cassette:
    """One segment's mesh and figures.

    Attributes:
        vertices: (4n + 4, 3) outer top and bottom corners and centres, then the cavity's.
        faces: (8n, 3) triangles, outward on the outer skin and inward on the cavity.
        corners: global ids of the cell's corners (side faces are shared by these ids).
        grounded: the cell has a face lying on the ground.
        mid_area: area of the cell on the mid-surface (m²).
    """

    vertices: Array
    faces: NDArray[np.int64]
    corners: tuple[int, ...]
    grounded: bool
    mid_area: float


def _offsets(shape: ShellShape, X: Array, thickness: float) -> tuple[Array, Array]:
    """Top and bottom points of mid-surface points X (n, 3): ± half the thickness, normal to
    the shell, along the normal turned towards the horizontal near the ground."""
    n = shape.normals_at(X[:, :2])
    blend = np.clip(1.0 - X[:, 2] / GROUND_BLEND, 0.0, 1.0) ** 2
    d = n.copy()
    d[:, 2] -= blend * n[:, 2]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    reach = 0.5 * thickness / np.einsum("ij,ij->i", d, n)
    return X + reach[:, None] * d, X - reach[:, None] * d


def _fan_area(c: Array, ring: Array) -> float:
    return float(
        0.5 * np.linalg.norm(np.cross(ring - c, np.roll(ring, -1, axis=0) - c), axis=1).sum()
    )


def _line_distance(c: Array, a: Array, b: Array) -> Array:
    e = b - a
    t = np.einsum("ij,ij->i", c - a, e) / np.einsum("ij,ij->i", e, e)
    return np.linalg.norm(c - (a + t[:, None] * e), axis=1)


def _faces(n: int, corners: tuple[int, ...]) -> NDArray[np.int64]:
    T, B, tc, bc = np.arange(n), n + np.arange(n), 2 * n, 2 * n + 1
    k1 = np.roll(np.arange(n), -1)
    tri = [np.column_stack([np.full(n, tc), T, T[k1]]), np.column_stack([np.full(n, bc), B[k1], B])]
    for k in range(n):
        a, b = corners[k], corners[k1[k]]
        if a < b:
            tri.append(np.array([[T[k], B[k], B[k1[k]]], [T[k], B[k1[k]], T[k1[k]]]]))
        else:
            tri.append(np.array([[T[k], B[k], T[k1[k]]], [B[k], B[k1[k]], T[k1[k]]]]))
    outer = np.vstack(tri)
    inner = outer[:, ::-1] + (2 * n + 2)
    return np.vstack([outer, inner]).astype(np.int64)


def cassettes(
    shape: ShellShape, tess: Tessellation, thickness: float, plate: float, rim: float
) -> list[Cassette]:
    """The hollow cassette of every cell, in the tessellation's cell order."""
    X = shape.lift(tess.points, grounded=tess.grounded)
    top, bottom = _offsets(shape, X, thickness)
    Xc = shape.lift(tess.centres)
    top_c, bottom_c = _offsets(shape, Xc, thickness)
    plate_c = plate / thickness * (top_c - bottom_c)
    out = []
    for i, corners in enumerate(tess.cells):
        idx = list(corners)
        T, B = top[idx], bottom[idx]
        tc, bc = top_c[i], bottom_c[i]
        step = plate / thickness * (T - B)
        T_in, B_in = T - step, B + step
        tc_in, bc_in = tc - plate_c[i], bc + plate_c[i]
        ring = X[idx]
        width = _line_distance(Xc[i], ring, np.roll(ring, -1, axis=0)).min()
        keep = 1.0 - min(rim / width, MAX_SHRINK)
        T_in = tc_in + keep * (T_in - tc_in)
        B_in = bc_in + keep * (B_in - bc_in)
        V = np.vstack([T, B, tc, bc, T_in, B_in, tc_in, bc_in])
        grounded = bool(np.any(tess.grounded[idx] & np.roll(tess.grounded[idx], -1)))
        out.append(
            Cassette(V, _faces(len(idx), corners), corners, grounded, _fan_area(Xc[i], ring))
        )
    return out
