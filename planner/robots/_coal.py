"""Adapter: coal collision geometry of robot shapes and element hulls (paper §V-B, Fig. 2).

Only this module and :mod:`planner.scene` build coal objects. coal has no qhull here
(STACK.md §2): a convex shape's hull comes from trimesh (scipy), then becomes a coal Convex.
"""

from __future__ import annotations

import coal
import numpy as np
import trimesh
from numpy.typing import NDArray

from planner.robots.shapes import Shape

Array = NDArray[np.float64]


def convex_geometry(vertices: Array, faces: NDArray[np.int64]) -> coal.ConvexBase:
    """A coal Convex of a closed convex triangle mesh (vertices (n, 3), faces (m, 3))."""
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(faces), len(vertices))
    bvh.addVertices(np.asarray(vertices, dtype=float))
    bvh.addTriangles(np.asarray(faces, dtype=np.int64))
    bvh.endModel()
    bvh.buildConvexRepresentation(False)
    return bvh.convex


def shape_geometry(s: Shape) -> coal.CollisionGeometry:
    """The coal geometry of a robot shape, in the shape frame."""
    if s.kind == "box":
        return coal.Box(*s.dims)
    if s.kind == "sphere":
        return coal.Sphere(s.dims[0])
    if s.kind == "capsule":
        return coal.Capsule(s.dims[0], s.dims[1])
    if s.kind == "convex":
        hull = trimesh.convex.convex_hull(s.points)
        return convex_geometry(np.asarray(hull.vertices, dtype=float), np.asarray(hull.faces))
    return coal.Cylinder(s.dims[0], s.dims[1])
