"""coal distances for P_full: the nearest points of the slot filling and the exact check's
clearance bound (the adapter of paper §III-B's collision rows g_path ≤ 0 to coal).

Owns :class:`_Distances` (coal itself through :mod:`planner.meshes`): signed distances and normals
between capsules, element hulls and obstacles (:mod:`planner.bounds.full.slots` turns them
into the planes of the half-space rows), and a lower bound on the clearance of a state
(:meth:`planner.bounds.full.check.PathChecker.check` skips motion by it).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.bounds.full.constants import CLEARANCE_HORIZON
from planner.bounds.full.phases import Phase
from planner.meshes import (
    aabb,
    box_object,
    capsule_object,
    collision_object,
    convex_object,
    copy_at,
    place,
    primitive_geometry,
    separation,
)
from planner.problem import BoundProblem
from planner.robots.fleet import GROUND_NAME, Fleet, Robot

Array = NDArray[np.float64]


class _Distances:
    """coal distances between capsules and convex hulls (:mod:`planner.meshes`), for the slot
    filling."""

    def __init__(self, problem: BoundProblem) -> None:
        self._static_key: Any = None
        self._static: tuple[list[str], Array] = ([], np.zeros((0, 2, 3)))
        self.scene = problem.scene
        self.design = problem.design
        self._objs: dict[str, Any] = {}

    def _hull_object(self, name: str) -> Any:
        obj = self._objs.get(name)
        if obj is None:
            scene = self.scene
            if name.startswith("keep-out:"):
                lo, hi = scene.keep_out_boxes[name]
                obj = box_object(lo, hi)
            else:
                eid = name.split(":", 1)[1]
                h = scene.hulls[eid]
                obj = convex_object(h.vertices, h.faces, self.design.element(eid).T_world_element)
            self._objs[name] = obj
        return obj

    def capsule_obstacle(self, ends: Array, radius: float, name: str) -> tuple[float, Array]:
        """Signed distance of a capsule to the obstacle ``name``; normal towards the capsule."""
        return separation(capsule_object(ends, radius), self._hull_object(name))

    def capsule_element(self, ends: Array, radius: float, eid: str) -> tuple[float, Array]:
        """The same against an element's hull in its own frame (ends in that frame)."""
        return separation(capsule_object(ends, radius), self._local(eid))

    def _local(self, eid: str) -> Any:
        """An element's hull as a coal object in its own frame."""
        key = f"local:{eid}"
        obj = self._objs.get(key)
        if obj is None:
            h = self.scene.hulls[eid]
            obj = self._objs[key] = convex_object(h.vertices, h.faces)
        return obj

    def element_obstacle(self, eid: str, T: Array, name: str) -> tuple[float, Array]:
        """Signed distance of an element's hull at pose T to an obstacle; normal towards it."""
        return separation(copy_at(self._local(eid), T), self._hull_object(name))

    def _shape_object(self, robot: Robot, shape: Any, T: Array) -> Any:
        key = f"shape:{robot.name}/{shape.name}"
        obj = self._objs.get(key)
        if obj is None:
            obj = self._objs[key] = collision_object(primitive_geometry(shape))
        place(obj, T)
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
        names_s, boxes_s = self._statics(phase)
        bodies: list[tuple[str, Robot, Any, Any]] = []
        boxes = []
        for r in fleet.robots:
            for sh, T in zip(r.shapes, r.shape_poses(q[r.name]), strict=True):
                obj = self._shape_object(r, sh, T)
                bodies.append((r.name, r, sh, obj))
                boxes.append(aabb(obj))
        e_obj = copy_at(self._local(phase.element), phase.element_pose(q, fleet))
        B = np.array([*boxes, aabb(e_obj)])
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
                    best = min(best, separation(obj, self._hull_object(names_s[o]))[0])
                if frozenset((sh.name, GROUND_NAME)) not in r.allowed:
                    best = min(best, float(B[k, 0, 2]) - ground)
            exempt = sh.name in r.tool_shapes and agent == phase.holder
            if not exempt and (agent in phase.moving or moving_e) and GB[k, e_index] < best:
                best = min(best, separation(obj, e_obj)[0])
        for k1, (a1, r1, s1, o1) in enumerate(bodies):
            for k2 in range(k1 + 1, len(bodies)):
                a2, _, s2, o2 = bodies[k2]
                if a1 not in phase.moving and a2 not in phase.moving:
                    continue
                if a1 == a2 and (s1.link == s2.link or frozenset((s1.name, s2.name)) in r1.allowed):
                    continue
                if GB[k1, k2] < best:
                    best = min(best, separation(o1, o2)[0])
        if moving_e:
            for o in np.flatnonzero(G[e_index] < best):
                best = min(best, separation(e_obj, self._hull_object(names_s[o]))[0])
            best = min(best, float(B[e_index, 0, 2]) - ground)
        return best
