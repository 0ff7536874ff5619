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
from dataclasses import dataclass, field

import manifold3d
import numpy as np
import shapely
import trimesh
from shapely.geometry import MultiPolygon, Polygon

from planner import constants as K
from planner.design import GROUND, Array, Contact, Element, Interface, JointModel
from planner.errors import GeometryError


@dataclass(eq=False)
class Facets:
    """The planar faces of one element at its target pose, with outlines made on demand.

    Triangles are grouped by plane (normal and offset equal to about 1e-6); a group's outline
    is the union of its triangles in the plane's (u, v) coordinates, computed only when the
    group meets another element's face, which few groups do.

    Attributes:
        normals: (f, 3) outward unit normals.
        offsets: (f,) plane offsets: ``normal · x = offset``.
        centres: (f, 3) mean of each group's vertices (a point in its plane).
        u, v: (f, 3) in-plane bases.
        lo, hi: (f, 3) bounds of each group's vertices.
        groups: triangle indices of each group.
        triangles: (m, 3, 3) the element's triangles, world frame.
    """

    normals: Array
    offsets: Array
    centres: Array
    u: Array
    v: Array
    lo: Array
    hi: Array
    groups: list[np.ndarray]
    triangles: Array
    _outlines: dict[int, Polygon | MultiPolygon] = field(default_factory=dict)

    def outline(self, k: int) -> Polygon | MultiPolygon:
        """The outline of group k, in its (u, v) coordinates."""
        if k not in self._outlines:
            uv = np.stack(
                [
                    self.triangles[self.groups[k]] @ self.u[k],
                    self.triangles[self.groups[k]] @ self.v[k],
                ],
                axis=-1,
            )
            polys = [Polygon(t) for t in uv]
            self._outlines[k] = shapely.union_all([p for p in polys if p.area > 1e-12]).buffer(0)
        return self._outlines[k]


def _bases(n: Array) -> tuple[Array, Array]:
    """(f, 3) in-plane unit vectors u, v for normals n (f, 3)."""
    a = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(n, a)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(n, u)


def element_facets(element: Element) -> Facets:
    """The planar faces of an element at its target pose (coplanar triangles grouped)."""
    tri = element.vertices_world[element.faces]  # (m, 3, 3)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    keep = area2 > 2e-12
    tri, cross, area2 = tri[keep], cross[keep], area2[keep]
    normals = cross / area2[:, None]
    offsets = np.einsum("ij,ij->i", normals, tri[:, 0])
    keys = np.round(np.column_stack([normals, offsets]) * 1e6).astype(np.int64)
    _, label = np.unique(keys, axis=0, return_inverse=True)
    label = label.ravel()
    order = np.argsort(label, kind="stable")
    cuts = np.flatnonzero(np.diff(label[order])) + 1
    groups = np.split(order, cuts)
    w = area2[:, None]
    n = np.stack([(normals[g] * w[g]).sum(axis=0) for g in groups])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    pts = [tri[g].reshape(-1, 3) for g in groups]
    centres = np.stack([p.mean(axis=0) for p in pts])
    off = np.einsum("ij,ij->i", centres, n)
    u, v = _bases(n)
    lo = np.stack([p.min(axis=0) for p in pts])
    hi = np.stack([p.max(axis=0) for p in pts])
    return Facets(n, off, centres, u, v, lo, hi, groups, tri)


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


def _to_3d(poly: Polygon, u: Array, v: Array, n: Array, offset: float) -> Array:
    xy = np.asarray(poly.exterior.coords)[:-1]
    return xy[:, :1] * u + xy[:, 1:2] * v + offset * n


def face_interfaces(fa: Facets, fb: Facets) -> list[Interface]:
    """Interfaces between two elements' faces; normals point from a into b."""
    cos_tol = np.cos(K.CONTACT_ANGLE_TOLERANCE)
    tol = K.CONTACT_PLANE_TOLERANCE
    # Coplanar: each face's centre lies within tol of the other's plane (both ways, since the
    # normals may differ by up to the angle tolerance).
    a_to_b = np.abs(fa.centres @ fb.normals.T - fb.offsets[None, :])  # (fa, fb)
    b_to_a = np.abs(fb.centres @ fa.normals.T - fa.offsets[None, :]).T
    match = (fa.normals @ fb.normals.T < -cos_tol) & (a_to_b <= tol) & (b_to_a <= tol)
    match &= np.all(fa.lo[:, None] <= fb.hi[None] + tol, axis=2)
    match &= np.all(fb.lo[None] <= fa.hi[:, None] + tol, axis=2)
    found: list[Interface] = []
    for i, j in zip(*np.nonzero(match), strict=True):
        u, v, n, off = fa.u[i], fa.v[i], fa.normals[i], fa.offsets[i]
        M = np.array([[fb.u[j] @ u, fb.v[j] @ u], [fb.u[j] @ v, fb.v[j] @ v]])
        b_in_a = shapely.affinity.affine_transform(
            fb.outline(j), [M[0, 0], M[0, 1], M[1, 0], M[1, 1], 0, 0]
        )
        # On a fixed grid far below any tolerance: GEOS 3.14's floating overlay returns an
        # empty intersection for two equal faces whose vertices differ by 1e-17 (vault-49).
        overlap = shapely.intersection(fa.outline(i), b_in_a, grid_size=K.CONTACT_GRID).buffer(0)
        for part in _polygons(overlap):
            if part.area < K.CONTACT_MIN_AREA:
                continue
            poly = _to_3d(shapely.geometry.polygon.orient(part, 1.0), u, v, n, off)
            c = part.centroid
            point = c.x * u + c.y * v + off * n
            found.append(Interface(poly, n.copy(), point, float(part.area)))
    return found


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
    solid = trimesh.Trimesh(np.asarray(out.vert_properties[:, :3], dtype=float), out.tri_verts)
    with np.errstate(invalid="ignore", divide="ignore"):  # slivers have ~zero volume
        obb = solid.bounding_box_oriented
    extents = np.asarray(obb.primitive.extents, dtype=float)
    order = np.argsort(extents)
    T = np.asarray(obb.primitive.transform, dtype=float).copy()
    T[:3, :3] = T[:3, order]
    if np.linalg.det(T[:3, :3]) < 0:
        T[:3, 2] *= -1
    largest_face = float(extents[order[1]] * extents[order[2]])
    return Overlap(inter.volume() / max(largest_face, 1e-12), T, extents[order])


def _joint_interface(ea: Element, ov: Overlap) -> Interface:
    """The interface of an overlap joint (a lap the meshes leave uncut): the overlap box's
    mid-section, a rectangle across its thinnest axis, with the normal pointing a → b."""
    centre = ov.T_world_box[:3, 3]
    n, u, v = ov.T_world_box[:3, 0], ov.T_world_box[:3, 1], ov.T_world_box[:3, 2]
    if (centre - ea.com_world) @ n < 0:
        n, v = -n, -v  # keep (n, u, v) right-handed, so the polygon runs counter-clockwise
    hu, hv = ov.extents[1] / 2, ov.extents[2] / 2
    poly = np.stack(
        [centre + su * hu * u + sv * hv * v for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    )
    return Interface(poly, n.copy(), centre.copy(), float(ov.extents[1] * ov.extents[2]))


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
    facets: dict[int, Facets] = {}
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
        ov: Overlap | None = None
        inner = np.minimum(boxes[i, 1], boxes[j, 1]) - np.maximum(boxes[i, 0], boxes[j, 0])
        if np.all(inner > K.PENETRATION_TOLERANCE):
            for k in (i, j):
                if k not in solids:
                    solids[k] = _manifold(elements[k])
            sa, sb = solids[i], solids[j]
            if sa is not None and sb is not None:
                ov = overlap(sa, sb)
        depth = ov.depth if ov is not None else 0.0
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
        if not ifaces and ov is not None:
            ifaces = [_joint_interface(ea, ov)]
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
        f = element_facets(e)
        down = (f.normals[:, 2] <= -cos_tol) & (
            np.abs(-f.offsets - ground_z) <= K.CONTACT_PLANE_TOLERANCE
        )
        ifaces = []
        for k in np.flatnonzero(down):
            for part in _polygons(f.outline(int(k))):
                if part.area < K.CONTACT_MIN_AREA:
                    continue
                poly = _to_3d(
                    shapely.geometry.polygon.orient(part, 1.0),
                    f.u[k],
                    f.v[k],
                    f.normals[k],
                    f.offsets[k],
                )
                poly[:, 2] = ground_z
                c = part.centroid
                point = c.x * f.u[k] + c.y * f.v[k] + f.offsets[k] * f.normals[k]
                point[2] = ground_z
                ifaces.append(Interface(poly, np.array([0.0, 0.0, -1.0]), point, float(part.area)))
        if ifaces:
            out.append(Contact(e.id, GROUND, "face", tuple(ifaces), model))
    return tuple(out)
