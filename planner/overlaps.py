"""How deep two elements' solids overlap (manifold3d), and the interface of an overlap joint.

A contact between neighbours that overlap within the overlap tolerance carries the overlap's
depth; deeper, the pair interpenetrates (:class:`planner.errors.InterpenetrationError`) unless
it is a declared joint, whose interface is then the overlap's mid-section.
"""

from __future__ import annotations

from dataclasses import dataclass

import manifold3d
import numpy as np
import trimesh

from planner.design import Array, Element, Interface


def solid(e: Element) -> manifold3d.Manifold | None:
    """The element's closed solid at its target pose, or None when its mesh is not closed."""
    mesh = manifold3d.Mesh(
        vert_properties=np.ascontiguousarray(e.vertices_world, dtype=np.float32),
        tri_verts=np.ascontiguousarray(e.faces, dtype=np.uint32),
    )
    mesh.merge()
    m = manifold3d.Manifold(mesh)
    return None if m.status() != manifold3d.Error.NoError or m.is_empty() else m


@dataclass(frozen=True)
class Overlap:
    """The intersection of two solids, measured by its minimum-volume bounding box.

    Attributes:
        depth: mean thickness, m: the volume over the area of the box's largest face. For
            two boxes pushed into each other by d it is d; for slivers along edges where
            faces meet at a kink it stays near zero.
        T_world_box: (4, 4) the box frame, its axes sorted thinnest first.
        extents: (3,) the box's extents along those axes.
    """

    depth: float
    T_world_box: Array
    extents: Array


def overlap(ma: manifold3d.Manifold, mb: manifold3d.Manifold) -> Overlap | None:
    """The overlap of two solids, or None when they do not overlap."""
    inter = ma ^ mb
    if inter.is_empty() or inter.volume() < 1e-12:
        return None
    out = inter.to_mesh()
    body = trimesh.Trimesh(np.asarray(out.vert_properties[:, :3], dtype=float), out.tri_verts)
    with np.errstate(invalid="ignore", divide="ignore"):  # slivers have ~zero volume
        obb = body.bounding_box_oriented
    extents = np.asarray(obb.primitive.extents, dtype=float)
    order = np.argsort(extents)
    T = np.asarray(obb.primitive.transform, dtype=float).copy()
    T[:3, :3] = T[:3, order]
    if np.linalg.det(T[:3, :3]) < 0:
        T[:3, 2] *= -1
    largest_face = float(extents[order[1]] * extents[order[2]])
    return Overlap(inter.volume() / max(largest_face, 1e-12), T, extents[order])


def section_interface(ea: Element, ov: Overlap) -> Interface:
    """The interface of an overlap with no face contact (a lap the meshes leave uncut): the
    overlap box's mid-section, a rectangle across its thinnest axis, the normal pointing a → b."""
    centre = ov.T_world_box[:3, 3]
    n, u, v = ov.T_world_box[:3, 0], ov.T_world_box[:3, 1], ov.T_world_box[:3, 2]
    if (centre - ea.com_world) @ n < 0:
        n, v = -n, -v  # keep (n, u, v) right-handed, so the polygon runs counter-clockwise
    hu, hv = ov.extents[1] / 2, ov.extents[2] / 2
    poly = np.stack(
        [centre + su * hu * u + sv * hv * v for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    )
    return Interface(poly, n.copy(), centre.copy(), float(ov.extents[1] * ov.extents[2]))
