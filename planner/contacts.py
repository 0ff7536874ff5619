"""The contact graph: which elements touch which, with each interface's polygon and plane.

Two elements are in *face contact* where a planar patch of one (:mod:`planner.patches`) faces
a planar patch of the other: normals antiparallel within the angle tolerance, and, where the
two outlines overlap (both projected on the plane midway between their fitted planes), the
planes at most the plane tolerance apart at the overlap's centroid (or overlapping by up to
the overlap tolerance more), the overlap at least the minimum area large and minimum width
wide (:class:`~planner.contact_config.ContactConfig`). The overlap polygon, on that mid-plane,
is the interface the statics of §IV-C put contact forces on. Solids that overlap by up to the
overlap tolerance touch, and the contact carries the depth; deeper, they interpenetrate — an
error naming every such pair, unless the pair is a declared joint (or the design says
overlaps are joints), whose joinery the meshes leave out.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import manifold3d
import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from planner import constants as K
from planner.contact_config import ContactConfig
from planner.design import GROUND, Array, Contact, Element, Interface, JointModel
from planner.errors import InterpenetrationError, OverlapPair
from planner.overlaps import Overlap, overlap, section_interface, solid
from planner.patches import Patches, element_patches


@dataclass
class Geometry:
    """The elements' patches and solids, each made once, when first asked for.

    Attributes:
        elements: the elements, by position.
        config: the tolerances the patches are grouped with.
    """

    elements: tuple[Element, ...]
    config: ContactConfig
    _patches: dict[int, Patches] = field(default_factory=dict)
    _solids: dict[int, manifold3d.Manifold | None] = field(default_factory=dict)

    def patches(self, i: int) -> Patches:
        """The planar patches of element i."""
        if i not in self._patches:
            self._patches[i] = element_patches(self.elements[i], self.config)
        return self._patches[i]

    def solid(self, i: int) -> manifold3d.Manifold | None:
        """The closed solid of element i, None when its mesh is open."""
        if i not in self._solids:
            self._solids[i] = solid(self.elements[i])
        return self._solids[i]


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


def _polygons(g: object) -> list[Polygon]:
    if isinstance(g, Polygon):
        return [] if g.is_empty else [g]
    if hasattr(g, "geoms"):
        return [p for sub in g.geoms for p in _polygons(sub)]
    return []


def _projected(p: Patches, k: int, origin: Array, u: Array, v: Array) -> object:
    """Patch k's outline projected along the normal onto the plane (origin, u, v), in its
    (u, v) coordinates: the affine map from the patch's plane, translation included."""
    d = p.centres[k] - origin
    matrix = [p.u[k] @ u, p.v[k] @ u, p.u[k] @ v, p.v[k] @ v, d @ u, d @ v]
    return shapely.affinity.affine_transform(p.outline(k), matrix)


def _heights(n: Array, c: Array, q: Array, along: Array) -> Array:
    """Where the lines q + s·along (q: (k, 3) or (3,)) meet the plane through c with normal n:
    s, (k,) or ()."""
    return np.asarray((c - q) @ n / (n @ along))


def _basis(n: Array) -> tuple[Array, Array]:
    """In-plane unit vectors u, v for one unit normal n, with ``u × v = n`` (as
    :func:`planner.patches.bases`, without numpy's slow cross product on single vectors)."""
    x, y, z = float(n[0]), float(n[1]), float(n[2])
    if abs(x) < 0.9:  # u = n × e_x
        u = np.array([0.0, z, -y]) / np.hypot(y, z)
    else:  # u = n × e_y
        u = np.array([-z, 0.0, x]) / np.hypot(x, z)
    v = np.array([y * u[2] - z * u[1], z * u[0] - x * u[2], x * u[1] - y * u[0]])
    return u, v


def face_interfaces(pa: Patches, pb: Patches, config: ContactConfig) -> list[Interface]:
    """Interfaces between two elements' patches; normals point from a into b."""
    cos = -(pa.normals @ pb.normals.T)  # (p, q): 1 for antiparallel normals
    reach = config.plane_tolerance + config.overlap_tolerance
    match = cos >= np.cos(config.angle_tolerance)
    match &= np.all(pa.lo[:, None] <= pb.hi[None] + reach, axis=2)
    match &= np.all(pb.lo[None] <= pa.hi[:, None] + reach, axis=2)
    # Neither patch's centre can be further from the other's plane than the gap allowed at
    # their overlap plus what the tilt adds across the patch (a cheap test before the overlay).
    sin = np.sqrt(np.clip(1.0 - cos**2, 0.0, None))
    slack = reach + pa.residuals[:, None] + pb.residuals[None] + 1e-9
    d = pb.centres[None] - pa.centres[:, None]  # (p, q, 3)
    match &= np.abs(np.einsum("pqk,pk->pq", d, pa.normals)) <= slack + pb.radii[None] * sin
    match &= np.abs(np.einsum("pqk,qk->pq", d, pb.normals)) <= slack + pa.radii[:, None] * sin
    found: list[Interface] = []
    for i, j in zip(*np.nonzero(match), strict=True):
        na, nb, ca, cb = pa.normals[i], pb.normals[j], pa.centres[i], pb.centres[j]
        n = (na - nb) / np.linalg.norm(na - nb)  # the mid-plane, from a into b
        origin = (ca + cb) / 2
        u, v = _basis(n)
        # On a fixed grid far below any tolerance: GEOS 3.14's floating overlay returns an
        # empty intersection for two equal faces whose vertices differ by 1e-17 (vault-49).
        common = shapely.intersection(
            _projected(pa, i, origin, u, v),
            _projected(pb, j, origin, u, v),
            grid_size=K.CONTACT_GRID,
        ).buffer(0)
        smaller = min(pa.areas[i], pb.areas[j])
        for part in _polygons(common):
            if part.area < config.min_area or 2 * part.area / part.length < config.min_width:
                continue
            if part.area < config.min_cover * smaller:
                continue
            xy = np.asarray(orient(part, 1.0).exterior.coords)[:-1]
            corners = origin + xy[:, :1] * u + xy[:, 1:2] * v
            # The gap is linear over the overlap: its extremes are at the corners. The faces
            # bear on each other when they come within the band somewhere (a voussoir turned
            # by a few degrees rests on one edge of its joint and opens at the other).
            gaps = _heights(nb, cb, corners, n) - _heights(na, ca, corners, n)
            if gaps.min() > config.plane_tolerance or gaps.max() < -reach:
                continue
            c = part.centroid
            q = origin + c.x * u + c.y * v
            s_a, s_b = float(_heights(na, ca, q, n)), float(_heights(nb, cb, q, n))
            gap = s_b - s_a
            s = (s_a + s_b) / 2  # the interface lies midway between the two faces
            polygon = corners + s * n
            found.append(Interface(polygon, n.copy(), q + s * n, float(part.area), gap=gap))
    return found


def _overlap(geo: Geometry, i: int, j: int, boxes: Array, faces: bool) -> Overlap | None:
    """The overlap of elements i and j, measured where it can matter: for a pair in face
    contact once their boxes overlap by a millimetre, for any pair once by the tolerance."""
    inner = np.minimum(boxes[i, 1], boxes[j, 1]) - np.maximum(boxes[i, 0], boxes[j, 0])
    least = K.CONTACT_DEPTH_RESOLUTION if faces else geo.config.overlap_tolerance
    if not np.all(inner > least):
        return None
    sa, sb = geo.solid(i), geo.solid(j)
    return overlap(sa, sb) if sa is not None and sb is not None else None


def pair_contact(
    geo: Geometry,
    i: int,
    j: int,
    boxes: Array,
    *,
    declared: tuple[str, JointModel | None] | None,
    overlaps_are_joints: bool,
    default_model: JointModel,
    config: ContactConfig | None = None,
) -> Contact | OverlapPair | None:
    """The contact of elements i and j (``elements[i].id < elements[j].id``): a
    :class:`Contact`, an :class:`OverlapPair` when they interpenetrate deeper than the
    tolerance without being a joint, or None when they do not touch. ``config`` overrides the
    geometry's tolerances for matching faces (a looser one for a pair the file lists)."""
    cfg = config or geo.config
    ea, eb = geo.elements[i], geo.elements[j]
    ifaces = face_interfaces(geo.patches(i), geo.patches(j), cfg)
    ov = _overlap(geo, i, j, boxes, bool(ifaces))
    depth = ov.depth if ov is not None else 0.0
    deep = depth > cfg.overlap_tolerance
    is_joint = declared is not None or (deep and overlaps_are_joints)
    if deep and not is_joint:
        return OverlapPair(ea.id, eb.id, depth)
    if not ifaces and is_joint and ov is not None:
        ifaces = [section_interface(ea, ov)]
    if not ifaces:
        return None
    joint_type, model = declared if declared is not None else (None, None)
    return Contact(
        a=ea.id,
        b=eb.id,
        kind="joint" if is_joint else "face",
        interfaces=tuple(ifaces),
        model=model or default_model,
        joint_type=joint_type,
        depth=depth,
    )


def detect_contacts(
    geo: Geometry,
    *,
    default_model: JointModel,
    joints: Mapping[frozenset[str], tuple[str, JointModel | None]],
    overlaps_are_joints: bool,
    progress: Callable[[str, int, int], None] | None = None,
) -> tuple[Contact, ...]:
    """All element–element contacts; raises :class:`InterpenetrationError` naming every pair
    that overlaps deeper than the overlap tolerance (and is no joint).

    ``joints`` maps declared pairs to (joint type, joint model or None for the default).
    """
    elements = geo.elements
    boxes = np.stack([e.aabb_world for e in elements])
    pairs = candidate_pairs(boxes, geo.config.plane_tolerance)
    contacts: list[Contact] = []
    deep: list[OverlapPair] = []
    for n, (i, j) in enumerate(pairs):
        if progress is not None and (n % 50 == 0 or n == len(pairs) - 1):
            progress("contacts", n + 1, len(pairs))
        if elements[i].id > elements[j].id:
            i, j = j, i
        found = pair_contact(
            geo,
            i,
            j,
            boxes,
            declared=joints.get(frozenset((elements[i].id, elements[j].id))),
            overlaps_are_joints=overlaps_are_joints,
            default_model=default_model,
        )
        if isinstance(found, OverlapPair):
            deep.append(found)
        elif found is not None:
            contacts.append(found)
    if deep:
        raise InterpenetrationError(tuple(deep), geo.config.overlap_tolerance)
    return tuple(sorted(contacts, key=lambda c: (c.a, c.b)))


def ground_contacts(geo: Geometry, ground_z: float, model: JointModel) -> tuple[Contact, ...]:
    """Contacts of elements whose downward patches lie on the ground plane z = ground_z, within
    the plane and angle tolerances."""
    cfg = geo.config
    cos_tol = np.cos(cfg.angle_tolerance)
    out = []
    for i, e in enumerate(geo.elements):
        if e.aabb_world[0, 2] > ground_z + cfg.plane_tolerance:
            continue
        p = geo.patches(i)
        gap = p.centres[:, 2] - ground_z
        # As between faces: on the ground when it comes within the band somewhere (its
        # lowest corner), a bed turned by a few degrees rests on one edge.
        down = (p.normals[:, 2] <= -cos_tol) & (p.lo[:, 2] - ground_z <= cfg.plane_tolerance)
        down &= gap >= -(cfg.plane_tolerance + cfg.overlap_tolerance)
        ifaces = []
        for k in np.flatnonzero(down):
            for part in _polygons(p.outline(int(k))):
                tilt = abs(float(p.normals[k, 2]))
                area = part.area * tilt  # its footprint on the ground
                if area < cfg.min_area or 2 * part.area / part.length < cfg.min_width:
                    continue
                xy = np.asarray(orient(part, 1.0).exterior.coords)[:-1]
                poly = p.centres[k] + xy[:, :1] * p.u[k] + xy[:, 1:2] * p.v[k]
                poly[:, 2] = ground_z
                c = part.centroid
                point = p.centres[k] + c.x * p.u[k] + c.y * p.v[k]
                point[2] = ground_z
                down_n = np.array([0.0, 0.0, -1.0])
                ifaces.append(Interface(poly, down_n, point, float(area), gap=float(gap[k])))
        if ifaces:
            out.append(Contact(e.id, GROUND, "face", tuple(ifaces), model))
    return tuple(out)
