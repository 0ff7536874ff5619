"""The contact graph: which elements touch which, with each interface's polygon and plane.

Two elements are in *face contact* when a planar face of one lies on a planar face of the
other (planes within :data:`~planner.constants.CONTACT_PLANE_TOLERANCE`, normals antiparallel
within :data:`~planner.constants.CONTACT_ANGLE_TOLERANCE`) and the two face polygons overlap by
at least :data:`~planner.constants.CONTACT_MIN_AREA`. The overlap polygon is the interface the
statics of §IV-C put contact forces on. Solids that overlap deeper than
:data:`~planner.constants.PENETRATION_TOLERANCE` interpenetrate: an error, unless the pair is
a declared joint (or the design says overlaps are joints), whose joinery the meshes leave out.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

import manifold3d
import numpy as np
import shapely
import trimesh
from shapely.geometry import MultiPolygon, Polygon

from planner import constants as K
from planner.design import GROUND, Array, Contact, Element, Interface, JointModel
from planner.errors import GeometryError


@dataclass(frozen=True, eq=False)
class Facet:
    """A planar face of an element at its target pose: unit normal, offset, 2-D outline."""

    normal: Array  # (3,) outward
    offset: float  # plane: normal · x = offset
    u: Array  # (3,) in-plane basis
    v: Array  # (3,)
    outline: Polygon | MultiPolygon  # in (u, v) coordinates
    lo: Array  # (3,) bounds of the facet's vertices
    hi: Array


def _basis(n: Array) -> tuple[Array, Array]:
    a = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(n, a)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


def element_facets(element: Element) -> list[Facet]:
    """The planar faces of an element at its target pose (coplanar triangles merged)."""
    mesh = trimesh.Trimesh(element.vertices_world, element.faces, process=True)
    groups: list[np.ndarray] = [np.asarray(f) for f in mesh.facets]
    in_facet = np.zeros(len(mesh.faces), dtype=bool)
    for g in groups:
        in_facet[g] = True
    groups += [np.array([i]) for i in np.flatnonzero(~in_facet)]
    facets = []
    for g in groups:
        areas = mesh.area_faces[g]
        if areas.sum() <= 1e-12:
            continue
        n = (mesh.face_normals[g] * areas[:, None]).sum(axis=0)
        n /= np.linalg.norm(n)
        tri = mesh.vertices[mesh.faces[g]]  # (k, 3, 3)
        u, v = _basis(n)
        uv = np.stack([tri @ u, tri @ v], axis=-1)  # (k, 3, 2)
        polys = [Polygon(t) for t, a in zip(uv, areas, strict=True) if a > 1e-12]
        outline = shapely.union_all(polys).buffer(0)
        if outline.is_empty:
            continue
        pts = tri.reshape(-1, 3)
        facets.append(
            Facet(n, float(pts.mean(axis=0) @ n), u, v, outline, pts.min(axis=0), pts.max(axis=0))
        )
    return facets


def candidate_pairs(boxes: Array, margin: float) -> list[tuple[int, int]]:
    """Index pairs (i < j) whose axis-aligned boxes (n, 2, 3) overlap when grown by ``margin``."""
    lo = boxes[:, 0] - margin
    hi = boxes[:, 1] + margin
    order = np.argsort(lo[:, 0])
    pairs = []
    for k, i in enumerate(order):
        rest = order[k + 1 :]
        rest = rest[lo[rest, 0] <= hi[i, 0]]
        if len(rest) == 0:
            continue
        ok = np.all((lo[rest] <= hi[i]) & (hi[rest] >= lo[i]), axis=1)
        pairs += [(min(i, j), max(i, j)) for j in rest[ok]]
    return sorted(pairs)


def _to_3d(poly: Polygon, f: Facet, offset: float) -> Array:
    xy = np.asarray(poly.exterior.coords)[:-1]
    return xy[:, :1] * f.u + xy[:, 1:2] * f.v + offset * f.normal


def face_interfaces(fa: list[Facet], fb: list[Facet]) -> list[Interface]:
    """Interfaces between two elements' facets; normals point from a into b."""
    cos_tol = np.cos(K.CONTACT_ANGLE_TOLERANCE)
    tol = K.CONTACT_PLANE_TOLERANCE
    found: list[Interface] = []
    for a in fa:
        for b in fb:
            if a.normal @ b.normal > -cos_tol:
                continue
            if abs(a.offset + b.offset) > tol:  # b's plane: -n·x = -offset_b
                continue
            if np.any(a.lo > b.hi + tol) or np.any(b.lo > a.hi + tol):
                continue
            overlap = shapely.intersection(a.outline, _reproject(b, a)).buffer(0)
            for part in _polygons(overlap):
                if part.area < K.CONTACT_MIN_AREA:
                    continue
                poly = _to_3d(shapely.geometry.polygon.orient(part, 1.0), a, a.offset)
                c = part.centroid
                point = c.x * a.u + c.y * a.v + a.offset * a.normal
                found.append(Interface(poly, a.normal.copy(), point, float(part.area)))
    return found


def _reproject(b: Facet, a: Facet) -> Polygon | MultiPolygon:
    """b's outline (in b's plane coordinates) expressed in a's plane coordinates."""
    M = np.array([[b.u @ a.u, b.v @ a.u], [b.u @ a.v, b.v @ a.v]])
    return shapely.affinity.affine_transform(b.outline, [M[0, 0], M[0, 1], M[1, 0], M[1, 1], 0, 0])


def _polygons(g: object) -> list[Polygon]:
    if isinstance(g, Polygon):
        return [] if g.is_empty else [g]
    if hasattr(g, "geoms"):
        return [p for sub in g.geoms for p in _polygons(sub)]
    return []


def _manifold(e: Element) -> manifold3d.Manifold | None:
    mesh = manifold3d.Mesh(
        vert_properties=np.ascontiguousarray(e.vertices_world, dtype=np.float32),
        tri_verts=np.ascontiguousarray(e.faces, dtype=np.uint32),
    )
    mesh.merge()
    m = manifold3d.Manifold(mesh)
    return None if m.status() != manifold3d.Error.NoError or m.is_empty() else m


def overlap(ma: manifold3d.Manifold, mb: manifold3d.Manifold) -> tuple[float, Array, Array]:
    """Depth (m) of the intersection of two solids, its centre (3,) and thinnest axis (3,).

    The depth is the intersection's mean thickness across its minimum-volume bounding box:
    its volume over the area of the box's largest face. For two boxes pushed into each other
    by d it is d; for slivers along edges where faces meet at a kink it stays near zero.
    """
    inter = ma ^ mb
    if inter.is_empty() or inter.volume() < 1e-12:
        return 0.0, np.zeros(3), np.zeros(3)
    out = inter.to_mesh()
    solid = trimesh.Trimesh(np.asarray(out.vert_properties[:, :3], dtype=float), out.tri_verts)
    with np.errstate(invalid="ignore", divide="ignore"):  # slivers have ~zero volume
        obb = solid.bounding_box_oriented
    extents = np.asarray(obb.primitive.extents)
    k = int(np.argmin(extents))
    largest_face = float(np.prod(np.delete(extents, k)))
    T = np.asarray(obb.primitive.transform)
    return inter.volume() / max(largest_face, 1e-12), T[:3, 3].copy(), T[:3, k].copy()


def _joint_interface(ea: Element, centre: Array, axis: Array) -> Interface:
    """A stand-in interface for an overlap joint: the overlap's mid-section, normal a → b."""
    n = axis if (centre - ea.com_world) @ axis >= 0 else -axis
    u, v = _basis(n)
    return Interface(np.array([centre + 0.01 * (u + v)]), n, centre, 0.0)


def detect_contacts(
    elements: tuple[Element, ...],
    *,
    default_model: JointModel,
    joints: Mapping[frozenset[str], tuple[str, JointModel | None]],
    overlaps_are_joints: bool,
    progress: Callable[[str, int, int], None] | None = None,
) -> tuple[Contact, ...]:
    """All element–element contacts; raises :class:`GeometryError` for interpenetration.

    ``joints`` maps declared pairs to (joint type, joint model or None for the default).
    """
    boxes = np.stack([e.aabb_world for e in elements])
    pairs = candidate_pairs(boxes, K.CONTACT_PLANE_TOLERANCE)
    facets: dict[int, list[Facet]] = {}
    solids: dict[int, manifold3d.Manifold | None] = {}
    contacts: list[Contact] = []
    for n, (i, j) in enumerate(pairs):
        if progress is not None and (n % 50 == 0 or n == len(pairs) - 1):
            progress("contacts", n + 1, len(pairs))
        ea, eb = elements[i], elements[j]
        if ea.id > eb.id:
            ea, eb, i, j = eb, ea, j, i
        key = frozenset((ea.id, eb.id))
        declared = joints.get(key)
        for k in (i, j):
            if k not in facets:
                facets[k] = element_facets(elements[k])
        ifaces = face_interfaces(facets[i], facets[j])
        depth = 0.0
        section: tuple[Array, Array] | None = None
        inner = np.minimum(boxes[i, 1], boxes[j, 1]) - np.maximum(boxes[i, 0], boxes[j, 0])
        if np.all(inner > K.PENETRATION_TOLERANCE):
            for k in (i, j):
                if k not in solids:
                    solids[k] = _manifold(elements[k])
            sa, sb = solids[i], solids[j]
            if sa is not None and sb is not None:
                depth, centre, axis = overlap(sa, sb)
                section = (centre, axis)
        if depth > K.PENETRATION_TOLERANCE and declared is None and not overlaps_are_joints:
            raise GeometryError(
                f"elements {ea.id!r} and {eb.id!r} interpenetrate by {depth * 1000:.0f} mm "
                f"(more than {K.PENETRATION_TOLERANCE * 1000:.0f} mm). Move one of them, or, if "
                "this is a joint whose joinery (lap, notch) the meshes leave out, declare it in "
                'design.json \'joints\' or set "overlaps": "joints".',
                element=ea.id,
                others=(eb.id,),
                field="elements",
                code="elements-interpenetrate",
            )
        is_joint = declared is not None or depth > K.PENETRATION_TOLERANCE
        if not ifaces and not is_joint:
            continue
        if not ifaces and section is not None:
            ifaces = [_joint_interface(ea, *section)]
        if not ifaces:
            continue
        joint_type, model = declared if declared is not None else (None, None)
        contacts.append(
            Contact(
                a=ea.id,
                b=eb.id,
                kind="joint" if is_joint else "face",
                interfaces=tuple(ifaces),
                model=model or default_model,
                joint_type=joint_type,
                depth=depth,
            )
        )
    return tuple(sorted(contacts, key=lambda c: (c.a, c.b)))


def ground_contacts(
    elements: Iterable[Element], ground_z: float, model: JointModel
) -> tuple[Contact, ...]:
    """Contacts of elements whose downward faces lie on the ground plane z = ground_z."""
    cos_tol = np.cos(K.CONTACT_ANGLE_TOLERANCE)
    out = []
    for e in elements:
        if e.aabb_world[0, 2] > ground_z + K.CONTACT_PLANE_TOLERANCE:
            continue
        ifaces = []
        for f in element_facets(e):
            if f.normal[2] > -cos_tol or abs(-f.offset - ground_z) > K.CONTACT_PLANE_TOLERANCE:
                continue
            for part in _polygons(f.outline):
                if part.area < K.CONTACT_MIN_AREA:
                    continue
                poly = _to_3d(shapely.geometry.polygon.orient(part, 1.0), f, f.offset)
                poly[:, 2] = ground_z
                c = part.centroid
                point = c.x * f.u + c.y * f.v + f.offset * f.normal
                point[2] = ground_z
                ifaces.append(Interface(poly, np.array([0.0, 0.0, -1.0]), point, float(part.area)))
        if ifaces:
            out.append(Contact(e.id, GROUND, "face", tuple(ifaces), model))
    return tuple(out)
