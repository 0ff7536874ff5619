"""The exact geometry and the one coal adapter (paper §V-B, Fig. 2).

This is the planner's only module that imports coal (the independent replay,
``planner/verify/``, has its own adapter and shares nothing with this one); the rest of the
planner calls the small functions below and holds coal objects only through the aliases
:data:`CollisionObject`, :data:`CollisionGeometry`, :data:`CollisionRequest`. It owns:

* the coal geometry of a robot shape: :func:`shape_geometry` for the collision world
  (:mod:`planner.scene`) and the robots' pinocchio models, :func:`primitive_geometry` for the
  path bounds' exact check;
* the objects of the collision world: convex hulls, keep-out boxes, the ground, capsules
  along a segment; their poses and bounding boxes; collision and distance queries; the
  broad phase (:class:`BroadPhase`);
* the elements' exact triangle meshes (:class:`ElementMeshes`), with which the path bounds
  re-check where the hulls are too coarse.

coal has no qhull here (STACK.md §2): a convex shape's hull comes from trimesh (scipy), then
becomes a coal Convex.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, TypeAlias

import coal
import numpy as np
import trimesh
from numpy.typing import NDArray

from planner.design import Design

if TYPE_CHECKING:
    # planner.robots imports this module (a robot's pinocchio model holds coal geometries).
    from planner.robots.shapes import Shape

Array = NDArray[np.float64]

#: A coal collision object (a geometry at a pose), as the planner's annotations name it.
CollisionObject: TypeAlias = coal.CollisionObject
#: A coal geometry in its own frame.
CollisionGeometry: TypeAlias = coal.CollisionGeometry
#: A coal collision request (see :func:`collision_request`).
CollisionRequest: TypeAlias = coal.CollisionRequest


def _tf(T: Array) -> coal.Transform3s:
    return coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


# ---- geometries ------------------------------------------------------------------------------


def convex_geometry(vertices: Array, faces: NDArray[np.int64]) -> coal.ConvexBase:
    """A coal Convex of a closed convex triangle mesh (vertices (n, 3), faces (m, 3))."""
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(faces), len(vertices))
    bvh.addVertices(np.asarray(vertices, dtype=float))
    bvh.addTriangles(np.asarray(faces, dtype=np.int64))
    bvh.endModel()
    bvh.buildConvexRepresentation(False)
    return bvh.convex


def shape_geometry(s: Shape) -> CollisionGeometry:
    """The coal geometry of a robot shape, in the shape frame (a convex shape as its hull)."""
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


def primitive_geometry(s: Shape) -> CollisionGeometry:
    """The coal primitive of a robot shape (its exact geometry)."""
    if s.kind == "box":
        return coal.Box(*s.dims)
    if s.kind == "sphere":
        return coal.Sphere(float(s.dims[0]))
    if s.kind == "capsule":
        return coal.Capsule(float(s.dims[0]), float(s.dims[1]))
    return coal.Cylinder(float(s.dims[0]), float(s.dims[1]))


def shape_box_corners(s: Shape) -> Array:
    """(8, 3) corners of the box around a shape, in its body's frame."""
    if s.kind == "box":
        h = s.dims / 2
    elif s.kind == "sphere":
        h = np.full(3, s.dims[0])
    else:
        h = np.array([s.dims[0], s.dims[0], s.dims[1] / 2 + s.dims[0]])
    c = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
    return c @ s.T_link_shape[:3, :3].T + s.T_link_shape[:3, 3]


# ---- objects and their poses -----------------------------------------------------------------


def collision_object(geometry: CollisionGeometry, T_world: Array | None = None) -> CollisionObject:
    """A collision object of a geometry at a pose (4, 4), the identity when None."""
    return coal.CollisionObject(geometry, coal.Transform3s() if T_world is None else _tf(T_world))


def convex_object(
    vertices: Array, faces: NDArray[np.int64], T_world: Array | None = None
) -> CollisionObject:
    """A closed convex mesh (:func:`convex_geometry`) as a collision object at a pose."""
    return collision_object(convex_geometry(vertices, faces), T_world)


def copy_at(obj: CollisionObject, T_world: Array) -> CollisionObject:
    """A new collision object of ``obj``'s geometry at a pose (4, 4), its box computed."""
    return collision_object(obj.collisionGeometry(), T_world)


def box_object(lo: Array, hi: Array) -> CollisionObject:
    """An axis-aligned box between corners lo and hi (3,) (a keep-out zone)."""
    T = np.eye(4)
    T[:3, 3] = (lo + hi) / 2
    return collision_object(coal.Box(*(hi - lo)), T)


def ground_object(z: float) -> CollisionObject:
    """The ground: the half-space below height ``z`` (m)."""
    return collision_object(coal.Halfspace(np.array([0.0, 0.0, 1.0]), z))


def capsule_object(ends: Array, radius: float) -> CollisionObject:
    """A capsule of ``radius`` (m) around the segment ``ends`` (2, 3), world frame; a sphere
    when the segment is shorter than a nanometre."""
    a, b = ends
    axis = b - a
    length = float(np.linalg.norm(axis))
    if length < 1e-9:
        geom = coal.Sphere(radius)
        R = np.eye(3)
    else:
        z = axis / length
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        geom = coal.Capsule(radius, length)
    return coal.CollisionObject(geom, coal.Transform3s(R, (a + b) / 2))


def set_pose(obj: CollisionObject, T_world: Array) -> None:
    """Move an object to a pose (4, 4), leaving its bounding box where it was (exact pair
    queries do not read it; :func:`place` updates it too)."""
    obj.setTransform(_tf(T_world))


def place(obj: CollisionObject, T_world: Array) -> None:
    """Move an object to a pose (4, 4) and update its bounding box (:func:`aabb`)."""
    obj.setTransform(_tf(T_world))
    obj.computeAABB()


def aabb(obj: CollisionObject) -> Array:
    """(2, 3) lower and upper corner of an object's bounding box, world frame, as last
    computed (at construction or by :func:`place`)."""
    bb = obj.getAABB()
    return np.stack([np.asarray(bb.min_), np.asarray(bb.max_)])


# ---- queries ---------------------------------------------------------------------------------


def collision_request(tolerance: float) -> CollisionRequest:
    """A request under which two objects collide only when they overlap deeper than
    ``tolerance`` (m): coal's security margin is its negative, so touching is not colliding."""
    req = coal.CollisionRequest()
    req.security_margin = -tolerance
    return req


def collides(
    a: CollisionObject, b: CollisionObject, request: CollisionRequest | None = None
) -> bool:
    """Do two objects collide under ``request`` (coal's default when None: they meet)?"""
    res = coal.CollisionResult()
    coal.collide(a, b, coal.CollisionRequest() if request is None else request, res)
    return bool(res.isCollision())


def nearest(a: CollisionObject, b: CollisionObject) -> tuple[float, Array, Array]:
    """Signed distance (m, negative when penetrating) of two objects and their witness points
    (3,) on a and on b."""
    res = coal.DistanceResult()
    coal.distance(a, b, coal.DistanceRequest(), res)
    return (
        float(res.min_distance),
        np.array(res.getNearestPoint1(), dtype=float),
        np.array(res.getNearestPoint2(), dtype=float),
    )


def separation(a: CollisionObject, b: CollisionObject) -> tuple[float, Array]:
    """Signed distance (m) of two objects and the unit normal (3,) pointing from b towards a.

    coal's normal when it has one, else the direction between the witness points, else +z.
    """
    res = coal.DistanceResult()
    coal.distance(a, b, coal.DistanceRequest(), res)
    n = -np.asarray(res.normal, dtype=float)
    if float(np.linalg.norm(n)) < 1e-9:
        n = np.asarray(res.getNearestPoint1()) - np.asarray(res.getNearestPoint2())
    nn = float(np.linalg.norm(n))
    return float(res.min_distance), (n / nn if nn > 1e-9 else np.array([0.0, 0.0, 1.0]))


def penetration(a: CollisionObject, b: CollisionObject, tolerance: float) -> float | None:
    """Penetration (m) of two objects deeper than ``tolerance``, as deep as their deepest
    contact, else None. coal has no negative security margin for meshes: this collides at
    zero and measures."""
    req = coal.CollisionRequest()
    req.enable_contact = True
    req.num_max_contacts = 16
    res = coal.CollisionResult()
    coal.collide(a, b, req, res)
    if not res.isCollision():
        return None
    depth = _depth_from(res)
    return depth if depth > tolerance else None


def _depth_from(res: coal.CollisionResult) -> float:
    """Deepest penetration among a result's contacts (m, ≥ 0)."""
    n = res.numContacts()
    if n == 0:
        return 0.0
    return max(0.0, max(-float(res.getContact(i).penetration_depth) for i in range(n)))


class BroadPhase:
    """Static objects in coal's dynamic AABB tree, for the nearest of them to a query object.

    Not thread-safe (coal's manager is not).
    """

    def __init__(self) -> None:
        """An empty tree."""
        self._manager = coal.DynamicAABBTreeCollisionManager()

    def add(self, obj: CollisionObject) -> None:
        """Register an object at its current pose (its box recomputed); :meth:`update` after."""
        obj.computeAABB()
        self._manager.registerObject(obj)

    def remove(self, obj: CollisionObject) -> None:
        """Unregister an object; :meth:`update` after."""
        self._manager.unregisterObject(obj)

    def setup(self) -> None:
        """Build the tree of the objects registered so far."""
        self._manager.setup()

    def update(self) -> None:
        """Rebalance the tree after objects were added or removed."""
        self._manager.update()

    def __len__(self) -> int:
        """Objects registered."""
        return int(self._manager.size())

    def min_distance(self, obj: CollisionObject) -> float:
        """The smallest distance (m, signed) from ``obj`` to a registered object, as the
        tree's default distance callback finds it."""
        cb = coal.DistanceCallBackDefault()
        self._manager.distance(obj, cb)
        return float(cb.data.result.min_distance)


# ---- the elements' exact meshes --------------------------------------------------------------


class ElementMeshes:
    """Exact triangle meshes of a design's elements as coal BVH models (built on first use).

    Not thread-safe (it reuses coal objects between queries).
    """

    def __init__(self, design: Design) -> None:
        """Meshes of ``design``'s elements; nothing is built until asked for."""
        self.design = design
        self._objs: dict[str, CollisionObject] = {}
        self._corners: dict[str, Array] = {}
        self._solids: dict[str, Any] = {}
        self._local: dict[str, CollisionObject] = {}
        self._probe = coal.CollisionObject(coal.Sphere(1e-6), coal.Transform3s())
        self._request = coal.DistanceRequest()
        self._tris: dict[str, tuple[Array, Array, Array, Array, Array, Array]] = {}
        self._cores: dict[tuple[float, float], CollisionObject] = {}

    def object(self, element_id: str, T_world_element: Array) -> CollisionObject:
        """The element's mesh as a collision object at a pose."""
        obj = self._objs.get(element_id)
        if obj is None:
            e = self.design.element(element_id)
            bvh = coal.BVHModelOBBRSS()
            bvh.beginModel(len(e.faces), len(e.vertices))
            bvh.addVertices(np.asarray(e.vertices, dtype=float))
            bvh.addTriangles(np.asarray(e.faces, dtype=np.int64))
            bvh.endModel()
            obj = self._objs[element_id] = coal.CollisionObject(bvh, coal.Transform3s())
        obj.setTransform(_tf(T_world_element))
        obj.computeAABB()
        return obj

    def corners(self, element_id: str) -> Array:
        """(8, 3) corners of the element's box in its own frame."""
        c = self._corners.get(element_id)
        if c is None:
            V = self.design.element(element_id).vertices
            lo, hi = V.min(axis=0), V.max(axis=0)
            c = np.array(
                [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
            )
            self._corners[element_id] = c
        return c

    def element_pair(
        self, a: str, T_a: Array, b: str, T_b: Array, tolerance: float, *, precise: bool = True
    ) -> float | None:
        """Penetration (m) of two elements' solids deeper than ``tolerance``, else None.

        Triangle-level collision cannot tell faces that touch (neighbours at their targets)
        from solids that overlap, so meshes that meet are intersected as solids (manifold3d).
        The depth is the larger of the deepest vertex of the overlap (a vertex on one surface,
        as far inside the other — exact for a sheet of overlap or a corner poking in) and the
        overlap's mean thickness 2·volume/area (for solids passing through each other).
        ``precise=False`` answers as soon as the mean thickness exceeds the tolerance.
        """
        oa = self.object(a, T_a)
        ob = self.object(b, T_b)
        req = coal.CollisionRequest()
        res = coal.CollisionResult()
        coal.collide(oa, ob, req, res)
        if not res.isCollision():
            return None
        ma, mb = self._solid(a), self._solid(b)
        if ma is None or mb is None:
            # An open mesh has no inside: the triangles meet, count it as contact-deep.
            return 2 * tolerance
        inter = ma.transform(np.ascontiguousarray(T_a[:3])) ^ mb.transform(
            np.ascontiguousarray(T_b[:3])
        )
        volume = float(inter.volume())
        if volume <= 0.0:
            return None
        area = float(inter.surface_area())
        depth = 2 * volume / area if area > 0 else 0.0
        if depth > tolerance and not precise:
            return depth  # deep already on average: enough to say that it collides
        mesh = inter.to_mesh64()
        V = np.asarray(mesh.vert_properties, dtype=float)[:, :3]
        F = np.asarray(mesh.tri_verts, dtype=np.int64)
        # Vertices and face centres of the overlap: each lies on one surface and inside the
        # other; the deepest is the overlap's depth (a face centre for a slab whose rim
        # vertices sit on both surfaces).
        P = np.concatenate([V, V[F].mean(axis=1)]) if len(F) else V
        for p in P:
            depth = max(depth, self.point_distance(a, T_a, p), self.point_distance(b, T_b, p))
        return depth if depth > tolerance else None

    def _solid(self, element_id: str) -> Any:
        """The element's mesh as a manifold3d solid in its own frame, None if not closed."""
        if element_id not in self._solids:
            import manifold3d

            e = self.design.element(element_id)
            mesh = manifold3d.Mesh64(
                vert_properties=np.asarray(e.vertices, dtype=np.float64),
                tri_verts=np.asarray(e.faces, dtype=np.uint64),
            )
            solid = manifold3d.Manifold(mesh)
            ok = solid.status() == manifold3d.Error.NoError and solid.volume() > 0
            self._solids[element_id] = solid if ok else None
        return self._solids[element_id]

    def shape_element(
        self,
        geometry: CollisionGeometry,
        T_world_shape: Array,
        element_id: str,
        T_world_element: Array,
        tolerance: float,
    ) -> float | None:
        """Penetration (m) of a primitive into an element's mesh deeper than ``tolerance``.

        Capsules and spheres (every tool of the default fleet) by :meth:`round_distance`,
        exact; other primitives by coal's contacts, as deep as the deepest one. Either only
        where the primitive meets the mesh's triangles (one primitive wholly inside an
        element passed through its surface on the way there, where the motion's previous
        states find it).
        """
        oe = self.object(element_id, T_world_element)
        os_ = coal.CollisionObject(geometry, _tf(T_world_shape))
        if isinstance(geometry, (coal.Capsule, coal.Sphere)):
            met = coal.CollisionResult()
            if not coal.collide(os_, oe, coal.CollisionRequest(), met):
                return None
            d = self.round_distance(geometry, T_world_shape, element_id, T_world_element)
            assert d is not None
            return -d if -d > tolerance else None
        return penetration(os_, oe, tolerance)

    def shape_distance(
        self,
        geometry: CollisionGeometry,
        T_world_shape: Array,
        element_id: str,
        T_world_element: Array,
    ) -> float:
        """Signed distance (m) between a primitive and an element's mesh; < 0 overlapping.

        Exact for capsules and spheres (:meth:`round_distance`); for other primitives coal's
        distance, whose negative values are one triangle's penetration, not the solid's.
        """
        d = self.round_distance(geometry, T_world_shape, element_id, T_world_element)
        if d is not None:
            return d
        oe = self.object(element_id, T_world_element)
        os_ = coal.CollisionObject(geometry, _tf(T_world_shape))
        res = coal.DistanceResult()
        coal.distance(os_, oe, self._request, res)
        return float(res.min_distance)

    def round_distance(
        self,
        geometry: CollisionGeometry,
        T_world_shape: Array,
        element_id: str,
        T_world_element: Array,
    ) -> float | None:
        """Signed distance (m; < 0: how deep) of a capsule or sphere from an element's solid;
        None for other primitives.

        A capsule is the set of points within its radius of its axis, so its distance is the
        axis's distance from the mesh minus the radius — exact, and continuous as the tool
        sinks in. (coal's own answer for a primitive overlapping a triangle mesh is the
        penetration of one triangle, which jumps as the tool crosses from one triangle to the
        next: a hook resting in a sloping face can read a millimetre there and centimetres a
        millimetre higher.) An axis inside the solid (the nearest surface point faces away)
        is the radius plus that distance deep; an axis through the surface, at least the
        radius.
        """
        if isinstance(geometry, coal.Capsule):
            radius, length = float(geometry.radius), 2 * float(geometry.halfLength)
        elif isinstance(geometry, coal.Sphere):
            radius, length = float(geometry.radius), 0.0
        else:
            return None
        core = self._cores.get((radius, length))
        if core is None:
            core = self._cores[(radius, length)] = coal.CollisionObject(
                coal.Capsule(0.0, length), coal.Transform3s()
            )
        core.setTransform(_tf(T_world_shape))
        oe = self.object(element_id, T_world_element)
        res = coal.DistanceResult()
        coal.distance(core, oe, self._request, res)
        d = float(res.min_distance)
        if d <= 0.0:
            return -radius
        R, o = T_world_element[:3, :3], T_world_element[:3, 3]
        axis = R.T @ (np.asarray(res.getNearestPoint1()) - o)
        surface = R.T @ (np.asarray(res.getNearestPoint2()) - o)
        if self._inside(element_id, axis, surface):
            return -(radius + d)
        return d - radius

    def _inside(self, element_id: str, point: Array, nearest: Array) -> bool:
        """Is ``point`` inside the element's solid, given its nearest point of the surface
        (both in the element's frame)? The sign of the offset along the angle-weighted
        pseudo-normal at that surface point (Bærentzen and Aanæs, 2005): the face's normal
        inside a face, the sum of both faces' on an edge, the corner-angle-weighted sum at a
        vertex — right at edges and corners too, where one face's normal is not."""
        v0, e1, e2, n, gram, corner = self._triangles(element_id)
        w = nearest - v0
        d20, d21 = np.einsum("ij,ij->i", w, e1), np.einsum("ij,ij->i", w, e2)
        d00, d01, d11, det = gram.T
        with np.errstate(divide="ignore", invalid="ignore"):
            b1 = (d11 * d20 - d01 * d21) / det
            b2 = (d00 * d21 - d01 * d20) / det
        bary = np.stack([1.0 - b1 - b2, b1, b2], axis=1)
        eps = 1e-6
        on = (np.abs(np.einsum("ij,ij->i", w, n)) < eps) & np.all(bary > -eps, axis=1)
        if not np.any(on):
            return False
        zero = bary[on] < eps
        count = zero.sum(axis=1)
        weight = np.where(count == 0, 2 * np.pi, np.pi)
        at_vertex = count >= 2
        if np.any(at_vertex):
            vertex = np.argmax(bary[on][at_vertex], axis=1)
            weight[at_vertex] = corner[on][at_vertex][np.arange(len(vertex)), vertex]
        pseudo = weight @ n[on]
        return float((point - nearest) @ pseudo) < 0.0

    def _triangles(self, element_id: str) -> tuple[Array, Array, Array, Array, Array, Array]:
        """The element's triangles for :meth:`_inside`, in its own frame: first corners,
        both edges from it, outward unit normals, the edges' Gram entries and determinant,
        and the interior angle at each corner."""
        found = self._tris.get(element_id)
        if found is None:
            e = self.design.element(element_id)
            V, F = np.asarray(e.vertices, dtype=float), np.asarray(e.faces, dtype=np.int64)
            a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
            # Outward whichever way the file winds its triangles: the signed volume says.
            if float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) < 0:
                b, c = c, b
            e1, e2 = b - a, c - a
            n = np.cross(e1, e2)
            n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
            d00 = np.einsum("ij,ij->i", e1, e1)
            d01 = np.einsum("ij,ij->i", e1, e2)
            d11 = np.einsum("ij,ij->i", e2, e2)
            gram = np.stack([d00, d01, d11, d00 * d11 - d01 * d01], axis=1)

            def angle(p: Array, q: Array, r: Array) -> Array:
                u, v = q - p, r - p
                cos = np.einsum("ij,ij->i", u, v) / np.maximum(
                    np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1), 1e-300
                )
                return np.arccos(np.clip(cos, -1.0, 1.0))

            corner = np.stack([angle(a, b, c), angle(b, c, a), angle(c, a, b)], axis=1)
            found = self._tris[element_id] = (a, e1, e2, n, gram, corner)
        return found

    def point_distance(self, element_id: str, T_world_element: Array, point: Array) -> float:
        """Distance (m) from a world point to the element's mesh surface."""
        oe = self._plain(element_id)
        # In the element's frame: the mesh stays put, only the probe moves.
        local = np.linalg.solve(T_world_element[:3, :3], np.asarray(point) - T_world_element[:3, 3])
        self._probe.setTranslation(local)
        res = coal.DistanceResult()
        coal.distance(self._probe, oe, self._request, res)
        return max(0.0, float(res.min_distance))

    def _plain(self, element_id: str) -> CollisionObject:
        """The element's mesh at the identity (for queries in its own frame)."""
        obj = self._local.get(element_id)
        if obj is None:
            geom = self.object(element_id, np.eye(4)).collisionGeometry()
            obj = self._local[element_id] = coal.CollisionObject(geom, coal.Transform3s())
        return obj
