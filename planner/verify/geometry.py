"""Exact geometry of the verifier: robot shapes and element meshes in coal, and how deep one
is inside another.

The verifier's own adapter to coal (the planner's is :mod:`planner.meshes`; they share
nothing). Depths are measured on the solids, not on triangles: a round shape (sphere,
capsule) is the set of points within its radius of its core (a point or a segment), so its
depth in a closed mesh is its radius less the core's distance from the surface, or its radius
plus that distance when the core is inside (the generalised winding number says which). Other
shapes take coal's deepest contact, and a mesh inside another the depth of its vertices.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import coal
import numpy as np
from numpy.typing import NDArray

from planner.design import Design
from planner.verify.robots import VShape

Array = NDArray[np.float64]


def _tf(T: Array) -> coal.Transform3s:
    return coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def winding(V: Array, F: NDArray[np.int64], points: Array) -> Array:
    """(k,) generalised winding number of a closed mesh (V, F) at points (k, 3): about ±1
    inside, 0 outside (Jacobson et al. 2013; the solid angle of each triangle by Van
    Oosterom and Strackee 1983)."""
    return _winding(V[F[:, 0]], V[F[:, 1]], V[F[:, 2]], points)


def _winding(A: Array, B: Array, C: Array, points: Array) -> Array:
    a, b, c = A[None] - points[:, None], B[None] - points[:, None], C[None] - points[:, None]
    la, lb, lc = (np.sqrt((x * x).sum(axis=2)) for x in (a, b, c))
    bc = np.stack(
        [
            b[..., 1] * c[..., 2] - b[..., 2] * c[..., 1],
            b[..., 2] * c[..., 0] - b[..., 0] * c[..., 2],
            b[..., 0] * c[..., 1] - b[..., 1] * c[..., 0],
        ],
        axis=2,
    )
    det = (a * bc).sum(axis=2)
    den = la * lb * lc + (a * b).sum(axis=2) * lc + (b * c).sum(axis=2) * la
    den += (c * a).sum(axis=2) * lb
    out: Array = np.arctan2(det, den).sum(axis=1) / (2 * np.pi)
    return out


def shape_geometry(s: VShape) -> coal.CollisionGeometry:
    """The coal geometry of a robot shape in its own frame."""
    if s.kind == "box":
        return coal.Box(*s.size)
    if s.kind == "sphere":
        return coal.Sphere(s.radius)
    if s.kind == "capsule":
        return coal.Capsule(s.radius, s.length)
    if s.kind == "cylinder":
        return coal.Cylinder(s.radius, s.length)
    import trimesh  # a convex shape's hull (coal has no qhull here)

    hull = trimesh.convex.convex_hull(s.points)
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(hull.faces), len(hull.vertices))
    bvh.addVertices(np.asarray(hull.vertices, dtype=float))
    bvh.addTriangles(np.asarray(hull.faces, dtype=np.int64))
    bvh.endModel()
    bvh.buildConvexRepresentation(False)
    return bvh.convex


@dataclass
class Meshes:
    """The design's element meshes as coal BVH models (built on first use), with the depth
    queries of the replay. Not thread-safe: it moves its coal objects between queries."""

    design: Design
    _objs: dict[str, coal.CollisionObject] = field(default_factory=dict)
    _cores: dict[float, coal.CollisionObject] = field(default_factory=dict)
    _shapes: dict[tuple[int, bool], coal.CollisionObject] = field(default_factory=dict)
    _tris: dict[str, tuple[Array, Array, Array, Array, Array]] = field(default_factory=dict)

    def obj(self, eid: str, T: Array) -> coal.CollisionObject:
        """Element ``eid``'s mesh as a collision object at world pose ``T``."""
        o = self._objs.get(eid)
        if o is None:
            e = self.design.element(eid)
            bvh = coal.BVHModelOBBRSS()
            bvh.beginModel(len(e.faces), len(e.vertices))
            bvh.addVertices(np.asarray(e.vertices, dtype=float))
            bvh.addTriangles(np.asarray(e.faces, dtype=np.int64))
            bvh.endModel()
            o = self._objs[eid] = coal.CollisionObject(bvh, coal.Transform3s())
        o.setTransform(_tf(T))
        o.computeAABB()
        return o

    def inside(self, eid: str, T: Array, points: Array) -> NDArray[np.bool_]:
        """Which world points (k, 3) lie inside element ``eid`` at pose ``T``."""
        tri = self._tris.get(eid)
        if tri is None:
            e = self.design.element(eid)
            V, F = np.asarray(e.vertices, float), e.faces
            tri = self._tris[eid] = (V[F[:, 0]], V[F[:, 1]], V[F[:, 2]], V.min(0), V.max(0))
        A, B, C, lo, hi = tri
        local = (np.asarray(points, dtype=float) - T[:3, 3]) @ T[:3, :3]
        out = np.zeros(len(local), dtype=bool)
        # Outside its box is outside the solid: no winding number needed.
        box = np.all((local >= lo) & (local <= hi), axis=1)
        if box.any():
            out[box] = np.abs(_winding(A, B, C, local[box])) > 0.5
        return out

    def _core(self, length: float, T: Array) -> coal.CollisionObject:
        o = self._cores.get(length)
        if o is None:
            o = self._cores[length] = coal.CollisionObject(
                coal.Capsule(0.0, length) if length > 0 else coal.Sphere(0.0), coal.Transform3s()
            )
        o.setTransform(_tf(T))
        o.computeAABB()
        return o

    def shape_depth(self, s: VShape, T_shape: Array, eid: str, T_e: Array) -> float:
        """How deep (m; ≤ 0: apart by that much, for round shapes) robot shape ``s`` at world
        pose ``T_shape`` is inside element ``eid`` at ``T_e``."""
        oe = self.obj(eid, T_e)
        if s.kind in ("capsule", "sphere"):
            length = s.length if s.kind == "capsule" else 0.0
            core = self._core(length, T_shape)
            res = coal.DistanceResult()
            coal.distance(core, oe, coal.DistanceRequest(), res)
            d = max(float(res.min_distance), 0.0)
            if d <= 1e-9:  # the core crosses the surface: at least its radius deep
                return s.radius
            p = np.asarray(res.getNearestPoint1(), dtype=float)
            if self.inside(eid, T_e, p[None])[0]:
                return s.radius + d
            return s.radius - d
        os_ = self._shape_obj(s, T_shape)
        req = coal.CollisionRequest()
        req.num_max_contacts = 64
        req.enable_contact = True
        res = coal.CollisionResult()
        coal.collide(os_, oe, req, res)
        if res.isCollision():
            return max(float(c.penetration_depth) for c in res.getContacts())
        if self.inside(eid, T_e, T_shape[:3, 3][None])[0]:
            return s.reach  # wholly inside: as deep as it is large, at least
        return 0.0

    def element_depth(self, a: str, T_a: Array, b: str, T_b: Array) -> float:
        """How deep (m) two elements' solids overlap: the deepest vertex of one inside the
        other, 0 when their surfaces do not meet."""
        oa, ob = self.obj(a, T_a), self.obj(b, T_b)
        res = coal.CollisionResult()
        coal.collide(oa, ob, coal.CollisionRequest(), res)
        if not res.isCollision():
            return 0.0
        depth = 0.0
        for x, Tx, y, Ty in ((a, T_a, b, T_b), (b, T_b, a, T_a)):
            V = self.design.element(x).vertices @ Tx[:3, :3].T + Tx[:3, 3]
            inner = V[self.inside(y, Ty, V)]
            for p in inner:
                depth = max(depth, self.point_distance(y, Ty, p))
        return depth

    def point_distance(self, eid: str, T_e: Array, p: Array) -> float:
        """Distance (m) from a world point to element ``eid``'s surface."""
        oe = self.obj(eid, T_e)
        probe = self._core(0.0, np.block([[np.eye(3), p[:, None]], [np.zeros((1, 3)), 1.0]]))
        res = coal.DistanceResult()
        coal.distance(probe, oe, coal.DistanceRequest(), res)
        return max(float(res.min_distance), 0.0)

    def shape_pair(self, a: VShape, T_a: Array, b: VShape, T_b: Array) -> float:
        """How deep (m) two robot shapes overlap (0 when apart)."""
        oa = self._shape_obj(a, T_a)
        ob = self._shape_obj(b, T_b, second=True)
        res = coal.DistanceResult()
        coal.distance(oa, ob, coal.DistanceRequest(), res)
        return max(0.0, -float(res.min_distance))

    def shape_box(self, s: VShape, T_s: Array, lo: Array, hi: Array) -> float:
        """How deep (m) a robot shape reaches into an axis-aligned box (a keep-out zone)."""
        oa = self._shape_obj(s, T_s)
        T = np.eye(4)
        T[:3, 3] = (lo + hi) / 2
        ob = coal.CollisionObject(coal.Box(*(hi - lo)), _tf(T))
        res = coal.DistanceResult()
        coal.distance(oa, ob, coal.DistanceRequest(), res)
        return max(0.0, -float(res.min_distance))

    def _shape_obj(self, s: VShape, T: Array, second: bool = False) -> coal.CollisionObject:
        key = (id(s), second)
        o = self._shapes.get(key)
        if o is None:
            o = self._shapes[key] = coal.CollisionObject(shape_geometry(s), coal.Transform3s())
        o.setTransform(_tf(T))
        o.computeAABB()
        return o
