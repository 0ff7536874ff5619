"""coal distances for P_full: the nearest points of the slot filling and the exact check's
clearance bound (the adapter of paper §III-B's collision rows g_path ≤ 0 to coal).

Owns :class:`_Distances`, the only module of P_full that imports coal: signed distances and normals
between capsules, element hulls and obstacles (:mod:`planner.bounds.full.slots` turns them
into the planes of the half-space rows), and a lower bound on the clearance of a state
(:meth:`planner.bounds.full.check.PathChecker.check` skips motion by it).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.bounds.full.config import CLEARANCE_HORIZON
from planner.bounds.full.phases import Phase
from planner.problem import BoundProblem
from planner.robots.fleet import GROUND_NAME, Fleet, Robot
from planner.verify import primitive_geometry

Array = NDArray[np.float64]


class _Distances:
    """coal distances between capsules and convex hulls (an adapter of the slot filling)."""

    def __init__(self, problem: BoundProblem) -> None:
        import coal

        self._coal = coal
        self._static_key: Any = None
        self._static: tuple[list[str], Array] = ([], np.zeros((0, 2, 3)))
        self.scene = problem.scene
        self.design = problem.design
        self._objs: dict[str, Any] = {}

    def _hull_object(self, name: str) -> Any:
        coal = self._coal
        obj = self._objs.get(name)
        if obj is None:
            scene = self.scene
            if name.startswith("keep-out:"):
                lo, hi = scene.keep_out_boxes[name]
                T = coal.Transform3s()
                T.setTranslation((lo + hi) / 2)
                obj = coal.CollisionObject(coal.Box(*(hi - lo)), T)
            else:
                eid = name.split(":", 1)[1]
                h = scene.hulls[eid]
                bvh = coal.BVHModelOBBRSS()
                bvh.beginModel(len(h.faces), len(h.vertices))
                bvh.addVertices(np.asarray(h.vertices, dtype=float))
                bvh.addTriangles(np.asarray(h.faces, dtype=np.int64))
                bvh.endModel()
                bvh.buildConvexRepresentation(False)
                T_e = self.design.element(eid).T_world_element
                obj = coal.CollisionObject(
                    bvh.convex,
                    coal.Transform3s(
                        np.ascontiguousarray(T_e[:3, :3]), np.ascontiguousarray(T_e[:3, 3])
                    ),
                )
            self._objs[name] = obj
        return obj

    def _capsule(self, ends: Array, radius: float) -> Any:
        coal = self._coal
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

    def _distance(self, o1: Any, o2: Any) -> tuple[float, Array]:
        """Signed distance and the unit normal pointing from o2 towards o1."""
        coal = self._coal
        res = coal.DistanceResult()
        coal.distance(o1, o2, coal.DistanceRequest(), res)
        n = -np.asarray(res.normal, dtype=float)
        if float(np.linalg.norm(n)) < 1e-9:
            n = np.asarray(res.getNearestPoint1()) - np.asarray(res.getNearestPoint2())
        nn = float(np.linalg.norm(n))
        return float(res.min_distance), (n / nn if nn > 1e-9 else np.array([0.0, 0.0, 1.0]))

    def capsule_obstacle(self, ends: Array, radius: float, name: str) -> tuple[float, Array]:
        """Signed distance of a capsule to the obstacle ``name``; normal towards the capsule."""
        return self._distance(self._capsule(ends, radius), self._hull_object(name))

    def capsule_element(self, ends: Array, radius: float, eid: str) -> tuple[float, Array]:
        """The same against an element's hull in its own frame (ends in that frame)."""
        return self._distance(self._capsule(ends, radius), self._local(eid))

    def _local(self, eid: str) -> Any:
        """An element's hull as a coal object in its own frame."""
        coal = self._coal
        key = f"local:{eid}"
        obj = self._objs.get(key)
        if obj is None:
            h = self.scene.hulls[eid]
            bvh = coal.BVHModelOBBRSS()
            bvh.beginModel(len(h.faces), len(h.vertices))
            bvh.addVertices(np.asarray(h.vertices, dtype=float))
            bvh.addTriangles(np.asarray(h.faces, dtype=np.int64))
            bvh.endModel()
            bvh.buildConvexRepresentation(False)
            obj = self._objs[key] = coal.CollisionObject(bvh.convex, coal.Transform3s())
        return obj

    def element_obstacle(self, eid: str, T: Array, name: str) -> tuple[float, Array]:
        """Signed distance of an element's hull at pose T to an obstacle; normal towards it."""
        coal = self._coal
        obj = self._local(eid)
        moved = coal.CollisionObject(
            obj.collisionGeometry(),
            coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3])),
        )
        return self._distance(moved, self._hull_object(name))

    def _shape_object(self, robot: Robot, shape: Any, T: Array) -> Any:
        coal = self._coal
        key = f"shape:{robot.name}/{shape.name}"
        obj = self._objs.get(key)
        if obj is None:
            obj = self._objs[key] = coal.CollisionObject(
                primitive_geometry(shape), coal.Transform3s()
            )
        obj.setTransform(
            coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))
        )
        obj.computeAABB()
        return obj

    def _statics(self, phase: Phase) -> tuple[list[str], Array]:
        """Names and boxes (n, 2, 3) of the static obstacles of a phase (cached per phase)."""
        key = (phase.k, phase.element, phase.placed)
        if self._static_key != key:
            placed = sorted(phase.placed)
            names = [f"element:{e}" for e in placed] + list(self.scene.keep_out_boxes)
            boxes = [self.scene.element_box(e) for e in placed]
            boxes += list(self.scene.keep_out_boxes.values())
            self._static_key = key
            self._static = (names, np.stack(boxes) if boxes else np.zeros((0, 2, 3)))
        return self._static

    def clearance(self, phase: Phase, q: Mapping[str, Array], fleet: Fleet) -> float:
        """A lower bound (m) on the distance between anything that moves in the phase and
        anything else (hulls and the robots' primitives), pairs the scene exempts left out;
        ``CLEARANCE_HORIZON`` when nothing is nearer than that."""
        coal = self._coal
        names_s, boxes_s = self._statics(phase)
        bodies: list[tuple[str, Robot, Any, Any]] = []
        boxes = []
        for r in fleet.robots:
            for sh, T in zip(r.shapes, r.shape_poses(q[r.name]), strict=True):
                obj = self._shape_object(r, sh, T)
                bb = obj.getAABB()
                bodies.append((r.name, r, sh, obj))
                boxes.append((np.asarray(bb.min_), np.asarray(bb.max_)))
        T_e = phase.element_pose(q, fleet)
        e_obj = coal.CollisionObject(
            self._local(phase.element).collisionGeometry(),
            coal.Transform3s(np.ascontiguousarray(T_e[:3, :3]), np.ascontiguousarray(T_e[:3, 3])),
        )
        e_obj.computeAABB()
        bb = e_obj.getAABB()
        B = np.array([[lo, hi] for lo, hi in boxes] + [[np.asarray(bb.min_), np.asarray(bb.max_)]])
        e_index = len(bodies)
        best = CLEARANCE_HORIZON
        ground = self.scene.ground_z
        moving_e = phase.holder is not None
        # box gaps of every body (robot shapes, then the element) to every static obstacle
        if len(boxes_s):
            G = np.linalg.norm(
                np.maximum(
                    0.0,
                    np.maximum(
                        B[:, None, 0] - boxes_s[None, :, 1], boxes_s[None, :, 0] - B[:, None, 1]
                    ),
                ),
                axis=2,
            )
        else:
            G = np.full((len(B), 0), np.inf)
        # and to each other
        GB = np.linalg.norm(
            np.maximum(
                0.0, np.maximum(B[:, None, 0] - B[None, :, 1], B[None, :, 0] - B[:, None, 1])
            ),
            axis=2,
        )
        for k, (agent, r, sh, obj) in enumerate(bodies):
            if agent in phase.moving:
                for o in np.flatnonzero(G[k] < best):
                    best = min(best, self._distance(obj, self._hull_object(names_s[o]))[0])
                if frozenset((sh.name, GROUND_NAME)) not in r.allowed:
                    best = min(best, float(B[k, 0, 2]) - ground)
            exempt = sh.name in r.tool_shapes and agent == phase.holder
            if not exempt and (agent in phase.moving or moving_e) and GB[k, e_index] < best:
                best = min(best, self._distance(obj, e_obj)[0])
        for k1, (a1, r1, s1, o1) in enumerate(bodies):
            for k2 in range(k1 + 1, len(bodies)):
                a2, _, s2, o2 = bodies[k2]
                if a1 not in phase.moving and a2 not in phase.moving:
                    continue
                if a1 == a2 and (s1.link == s2.link or frozenset((s1.name, s2.name)) in r1.allowed):
                    continue
                if GB[k1, k2] < best:
                    best = min(best, self._distance(o1, o2)[0])
        if moving_e:
            for o in np.flatnonzero(G[e_index] < best):
                best = min(best, self._distance(e_obj, self._hull_object(names_s[o]))[0])
            best = min(best, float(B[e_index, 0, 2]) - ground)
        return best
