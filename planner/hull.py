"""The convex hulls of elements: the geometry the collision world and the NLPs share (§III-A).

:func:`hull_of` takes an element's convex hull and merges its nearly coplanar triangles into
faces (a faceted timber cassette has dozens of slivers, a face per facet would give the NLP as
many to touch and keep clear of), says which faces a tool may touch, and adds supporting
planes along the world's axes that no face gives (:func:`support_planes`). The collision world
(:mod:`planner.scene`) checks these hulls with coal; the NLPs bound elements by their planes
(:mod:`planner.nlp.instance`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh
from numpy.typing import NDArray

from planner.design import Element

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Hull:
    """The convex hull of an element, in the element frame.

    Attributes:
        vertices: (n, 3) hull vertices.
        faces: (m, 3) hull triangles (outward).
        planes: (f, 4) face planes ``[n, d]``, largest face first: inside is ``n · x <= d``,
            ``|n| = 1``. Nearly coplanar triangles (a faceted curved surface) share one plane,
            pushed out to the farthest of their vertices, so the planes' polytope contains
            the hull (it is at most ``FACE_MERGE_OFFSET`` larger).
        areas: (f,) area of each face, m².
        widths: (f,) inradius estimate of each face (2 · area / perimeter), m; 0 for a face
            the element's own surface, within ``TOUCH_FLATNESS`` of its plane, covers less
            than ``SOLID_FACE`` of (a hull face across the opening of a hollow element: there
            is nothing there for a tool to touch).
        support: (s, 4) supporting planes ``[n, d]`` of the hull that are not faces, normals
            along the world's axes at the element's target pose (in the element frame), the
            direction least like any face first. Separation bounds of the form "both ends of
            a segment outside one plane" need them: a tall vertical capsule beside an element
            whose side faces are sloped is outside no face plane (see ``support_planes``).
    """

    vertices: Array
    faces: NDArray[np.int64]
    planes: Array
    areas: Array
    widths: Array
    support: Array = field(default_factory=lambda: np.zeros((0, 4)))


#: Hull triangles whose normals differ by less than this angle (rad, 3°) and whose planes are
#: this close (m) form one face: timber cassettes are faceted, and a face per facet would give
#: the NLP dozens of slivers to touch and to keep clear of.
FACE_MERGE_ANGLE = 0.05
FACE_MERGE_OFFSET = 5e-3

#: A hull face is a surface a tool may touch when the mesh's own triangles lying in it (same
#: normal within FACE_MERGE_ANGLE, within TOUCH_FLATNESS of its plane) cover this share of
#: its area.
SOLID_FACE = 0.9

#: How far (m) the mesh's triangles under a touchable face may lie behind the face's plane
#: (twice FACE_MERGE_OFFSET: a merged face over a faceted curve stands up to that proud of
#: it). Where the tool lands above the mesh (a dished surface), P_pose and P_seq try another
#: face (``planner.nlp.solve``).
TOUCH_FLATNESS = 2 * FACE_MERGE_OFFSET


def hull_of(element: Element) -> Hull:
    """The convex hull of an element's mesh with (nearly) coplanar triangles merged into faces."""
    mesh = trimesh.Trimesh(element.vertices, element.faces, process=True)
    hull = mesh if mesh.is_convex else mesh.convex_hull
    V = np.asarray(hull.vertices, dtype=float)
    F = np.asarray(hull.faces, dtype=np.int64)
    normals = np.asarray(hull.face_normals)
    offsets = np.einsum("ij,ij->i", normals, V[F[:, 0]])
    areas = np.asarray(hull.area_faces)
    cos_tol = np.cos(FACE_MERGE_ANGLE)
    groups: list[list[int]] = []
    for i in np.argsort(-areas, kind="stable"):
        for g in groups:
            n0 = normals[g[0]]
            if n0 @ normals[i] > cos_tol and np.all(
                np.abs(V[F[i]] @ n0 - offsets[g[0]]) < FACE_MERGE_OFFSET
            ):
                g.append(int(i))
                break
        else:
            groups.append([int(i)])
    planes, face_areas, widths = [], [], []
    mesh_normals = np.asarray(mesh.face_normals)
    mesh_areas = np.asarray(mesh.area_faces)
    mesh_tris = np.asarray(mesh.vertices)[np.asarray(mesh.faces)]
    for g in groups:
        n = (normals[g] * areas[g, None]).sum(axis=0)
        n /= np.linalg.norm(n)
        d = float(np.max(V @ n))
        planes.append(np.append(n, d))
        a = float(areas[g].sum())
        face_areas.append(a)
        in_face = (mesh_normals @ n > cos_tol) & np.all(
            np.abs(mesh_tris @ n - d) < TOUCH_FLATNESS, axis=1
        )
        solid = float(mesh_areas[in_face].sum()) >= SOLID_FACE * a
        widths.append(2.0 * a / max(_outline_length(V, F[g], n), 1e-12) if solid else 0.0)
    order = np.argsort(-np.array(face_areas), kind="stable")
    P = np.array(planes)[order]
    R = element.T_world_element[:3, :3]
    return Hull(
        V,
        F,
        P,
        np.array(face_areas)[order],
        np.array(widths)[order],
        support_planes(V, P[:, :3], R.T),
    )


def support_planes(V: Array, normals: Array, directions: Array) -> Array:
    """(s, 4) supporting planes of the points ``V`` (n, 3) along the world axes ±x, ±y, ±z
    (``directions`` (3, 3): their coordinates as columns; ``R.T`` for an element at pose
    R), leaving out those within ``FACE_MERGE_ANGLE`` of a face normal (``normals`` (f, 3)),
    ordered by how unlike every face each one is (least like first)."""
    cands = np.concatenate([directions.T, -directions.T])
    likeness = np.max(cands @ normals.T, axis=1) if len(normals) else np.full(len(cands), -1.0)
    keep = likeness < np.cos(FACE_MERGE_ANGLE)
    order = [i for i in np.argsort(likeness, kind="stable") if keep[i]]
    return np.array([np.append(cands[i], float(np.max(V @ cands[i]))) for i in order]).reshape(
        -1, 4
    )


def _outline_length(V: Array, tris: NDArray[np.int64], n: Array) -> float:
    """Perimeter of a face made of triangles: the length of its edges used by one triangle."""
    count: dict[tuple[int, int], int] = {}
    for t in tris:
        for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            key = (min(a, b), max(a, b))
            count[key] = count.get(key, 0) + 1
    return float(sum(np.linalg.norm(V[a] - V[b]) for (a, b), c in count.items() if c == 1))
