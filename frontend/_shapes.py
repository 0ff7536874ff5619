"""Meshes of the robots' collision shapes, and poses as viser wants them (wxyz, position)."""

from __future__ import annotations

import numpy as np
import trimesh
from numpy.typing import NDArray

from planner.geometry import matrix_to_quat
from planner.robots.shapes import Shape

Array = NDArray[np.float64]

#: Segments around a capsule or cylinder: smooth enough at review distance, cheap in software
#: WebGL.
SECTIONS = 16


def shape_mesh(shape: Shape) -> tuple[Array, NDArray[np.int64]]:
    """(vertices (n, 3), faces (m, 3)) of a collision shape in its own frame.

    Capsules and cylinders lie along their frame's z axis, centred; boxes are centred.
    """
    if shape.kind == "box":
        mesh = trimesh.creation.box(extents=shape.dims)
    elif shape.kind == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=float(shape.dims[0]))
    elif shape.kind == "capsule":
        mesh = trimesh.creation.capsule(
            height=float(shape.dims[1]), radius=float(shape.dims[0]), count=[SECTIONS, SECTIONS]
        )
    else:
        mesh = trimesh.creation.cylinder(
            radius=float(shape.dims[0]), height=float(shape.dims[1]), sections=SECTIONS
        )
    return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64)


def wxyz_position(T: Array) -> tuple[Array, Array]:
    """(wxyz (4,), position (3,)) of a pose (4, 4)."""
    return matrix_to_quat(T[:3, :3]), np.asarray(T[:3, 3], dtype=float)
