"""The collision world: placed elements, ground, keep-out zones, the robots and what they hold.

The geometric side of the path constraints g_path of (1) (paper §III-A): a configuration of both
agents is valid when it is within the joint limits and nothing collides. Placed elements,
keep-out boxes and the ground are static coal objects in a broadphase (a dynamic AABB tree)
that grows incrementally as the plan places elements (:meth:`Scene.add_placed`); robots'
shapes and held elements move with the configuration. Touching is not colliding: coal's
security margin is the negative of a penetration tolerance of a few millimetres, so an
element resting on its neighbour at a contact face, or on the ground, is valid.

Elements are represented by their convex hulls (:mod:`planner.hull`), the same geometry the
NLP's constraints use; the robots' shapes are batched for the box tests by
:mod:`planner.shape_table`. This module owns the world and its queries; the coal objects and
queries come from :mod:`planner.meshes`. Queries take and return numpy arrays and frozen
dataclasses.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planner.config import SceneConfig
from planner.design import Design
from planner.hull import Hull, hull_of
from planner.meshes import (
    BroadPhase,
    CollisionObject,
    aabb,
    box_object,
    collides,
    collision_object,
    collision_request,
    convex_geometry,
    ground_object,
    nearest,
    place,
    set_pose,
    shape_geometry,
)
from planner.robots.fleet import GROUND_NAME, Fleet, Robot
from planner.robots.shapes import Shape
from planner.shape_table import ShapeTable, allowed, holds_with, shapes_exempt

Array = NDArray[np.float64]

#: An element whose pose is this close to its target (m, and per rotation-matrix entry) is at
#: its target: 0.1 mm, far below any placement tolerance and far above fitPose's residual.
TARGET_TOLERANCE = 1e-4


@dataclass(frozen=True)
class Held:
    """An element held by an agent, fixed to its tool by the grasp (Table I ``stable``).

    Attributes:
        element: element id.
        T_tool_element: (4, 4) element frame in the tool frame.
    """

    element: str
    T_tool_element: Array


@dataclass(frozen=True)
class State:
    """A configuration of every agent and what each holds.

    Attributes:
        q: agent name → (n_dof,) joint values; an agent left out stays at its home.
        held: agent name → the element it holds. Two agents may hold the same element at the
            instant of a handover.
    """

    q: Mapping[str, Array]
    held: Mapping[str, Held] = field(default_factory=dict)


@dataclass(frozen=True)
class Collision:
    """Two objects that overlap deeper than the tolerance.

    Attributes:
        a, b: names: ``crane/hook`` (robot shape), ``held:ID`` (element held), ``element:ID``
            (placed), ``keep-out:NAME``, ``@ground``.
        distance: signed distance (m), negative: penetration depth.
        point_a, point_b: (3,) witness points on a and b.
    """

    a: str
    b: str
    distance: float
    point_a: Array
    point_b: Array


@dataclass(frozen=True)
class Validity:
    """The answer to "is this state valid".

    Attributes:
        valid: within limits and nothing collides.
        collisions: the colliding pairs (only the first when asked to stop at the first).
        limit_violations: words for each joint outside its limits.
    """

    valid: bool
    collisions: tuple[Collision, ...] = ()
    limit_violations: tuple[str, ...] = ()

    @property
    def reason(self) -> str:
        """The failure in words (empty when valid)."""
        words = [
            f"{c.a} hits {c.b} ({-c.distance * 1e3:.1f} mm deep)"
            if np.isfinite(c.distance) and c.distance > -1e3
            else f"{c.a} hits {c.b}"
            for c in self.collisions
        ]
        return "; ".join(words + list(self.limit_violations))


@dataclass(frozen=True)
class Distance:
    """The closest pair of a state.

    Attributes:
        distance: signed distance (m), negative when penetrating.
        a, b: names of the two objects (as in :class:`Collision`).
        point_a, point_b: (3,) witness points.
    """

    distance: float
    a: str
    b: str
    point_a: Array
    point_b: Array


@dataclass(frozen=True)
class SegmentCheck:
    """The answer to "is the straight segment between two states valid".

    Attributes:
        valid: every checked state is valid.
        n_checked: states checked.
        t_invalid: fraction along the segment of the first invalid state, or None.
        q_invalid: agent → (n_dof,) configuration of the first invalid state, or None.
        validity: what was wrong there, or None.
    """

    valid: bool
    n_checked: int
    t_invalid: float | None = None
    q_invalid: Mapping[str, Array] | None = None
    validity: Validity | None = None


@dataclass(eq=False)
class _Moving:
    """A moving object of one query: a robot shape or a held element."""

    name: str
    obj: CollisionObject
    tolerance: float
    robot: Robot | None = None
    shape: Shape | None = None
    element: str | None = None
    holders: tuple[Robot, ...] = ()
    aabb: Array = field(default_factory=lambda: np.zeros((2, 3)))
    at_target: bool = False


class Scene:
    """The collision world of one design and fleet, grown as elements are placed.

    Not thread-safe (it reuses coal objects and pinocchio data between queries).
    """

    def __init__(self, design: Design, fleet: Fleet, config: SceneConfig | None = None) -> None:
        """Build every element's hull and coal object; nothing is placed yet."""
        self.design = design
        self.fleet = fleet
        self.config = config or SceneConfig()
        self.hulls: dict[str, Hull] = {e.id: hull_of(e) for e in design.elements}
        self._ids = [e.id for e in design.elements]
        self._index = {eid: i for i, eid in enumerate(self._ids)}
        self._static: dict[str, CollisionObject] = {}
        self._held_objs: dict[str, CollisionObject] = {}
        boxes = []
        for e in design.elements:
            h = self.hulls[e.id]
            geom = convex_geometry(h.vertices, h.faces)
            self._static[f"element:{e.id}"] = collision_object(geom, e.T_world_element)
            self._held_objs[e.id] = collision_object(geom, e.T_world_element)
            V = h.vertices @ e.T_world_element[:3, :3].T + e.T_world_element[:3, 3]
            boxes.append(np.stack([V.min(axis=0), V.max(axis=0)]))
        self._static_names = [f"element:{eid}" for eid in self._ids]
        self._boxes = np.stack(boxes) if boxes else np.zeros((0, 2, 3))
        self._placed = np.zeros(len(self._ids), dtype=bool)
        self._placed_cache: tuple[NDArray[np.int64], Array, Array] | None = None
        self.keep_out_boxes: dict[str, Array] = {}
        for k in design.site.keep_out:
            lo, hi = np.asarray(k.min, dtype=float), np.asarray(k.max, dtype=float)
            name = f"keep-out:{k.name}"
            self._static[name] = box_object(lo, hi)
            self.keep_out_boxes[name] = np.stack([lo, hi])
        self.ground_z = float(design.site.ground_z)
        self._ground = ground_object(self.ground_z)
        self._manager = BroadPhase()
        for name in self.keep_out_boxes:
            self._manager.add(self._static[name])
        self._manager.setup()
        self._robot_objs: dict[tuple[str, str], CollisionObject] = {
            (r.name, s.name): collision_object(shape_geometry(s))
            for r in fleet.robots
            for s in r.shapes
        }
        self._shapes = ShapeTable(fleet, self._robot_objs)

    # ---- the placed set ------------------------------------------------------------------

    @property
    def placed(self) -> frozenset[str]:
        """Ids of the elements in the world."""
        return frozenset(self._ids[i] for i in np.flatnonzero(self._placed))

    def add_placed(self, ids: Iterable[str]) -> None:
        """Put elements into the world at their target poses (incremental broadphase insert)."""
        for eid in ids:
            i = self._index[eid]
            if self._placed[i]:
                continue
            self._manager.add(self._static[f"element:{eid}"])
            self._placed[i] = True
        self._placed_cache = None
        self._manager.update()

    def remove_placed(self, ids: Iterable[str]) -> None:
        """Take elements out of the world (another branch of the search)."""
        for eid in ids:
            i = self._index[eid]
            if not self._placed[i]:
                continue
            self._manager.remove(self._static[f"element:{eid}"])
            self._placed[i] = False
        self._placed_cache = None
        self._manager.update()

    def sync(self, placed: Iterable[str]) -> None:
        """Make the placed set equal to ``placed`` by adding and removing the difference."""
        want = frozenset(placed)
        have = self.placed
        self.remove_placed(have - want)
        self.add_placed(sorted(want - have, key=self._index.__getitem__))

    def nearby(self, box: Array, margin: float = 0.0) -> tuple[str, ...]:
        """Placed elements whose bounding box meets ``box`` (2, 3) grown by ``margin``."""
        lo, hi = box[0] - margin, box[1] + margin
        ok = self._placed & np.all(self._boxes[:, 0] <= hi, axis=1)
        ok &= np.all(self._boxes[:, 1] >= lo, axis=1)
        return tuple(self._ids[i] for i in np.flatnonzero(ok))

    def element_box(self, element_id: str) -> Array:
        """(2, 3) bounding box of an element's hull at its target pose."""
        return self._boxes[self._index[element_id]].copy()

    # ---- queries -------------------------------------------------------------------------

    def check(self, state: State, *, stop_at_first: bool = False) -> Validity:
        """Is the state valid: every agent within its limits and no collision beyond tolerance.

        The candidate pairs come from bounding boxes computed for all robot shapes at once
        (their box corners through the forward kinematics, one batched product); coal's
        exact query runs only on pairs whose boxes meet, and a robot shape's coal object is
        moved only when it has such a pair. This is the sampler's validity checker (P_RRT),
        so its cost is mostly what Python does per query.
        """
        limits: list[str] = []
        for r in self.fleet.robots:
            if r.name in state.q:
                limits += r.limit_violations(np.asarray(state.q[r.name]))
        if limits and stop_at_first:
            return Validity(False, (), tuple(limits))
        table = self._shapes
        bodies = {
            r.name: r.kinematics.body_poses(np.asarray(state.q.get(r.name, r.home), dtype=float))
            for r in self.fleet.robots
        }
        poses, lo, hi = table.poses(bodies)
        held = self._held_list(state, bodies)
        tol_r = self.config.penetration_tolerance
        # Robot shapes against placed elements and keep-outs: one box test for all of them.
        idx, plo, phi = self._placed_boxes()
        near = (plo[0] <= hi[:, 0:1]) & (phi[0] >= lo[:, 0:1])
        for ax in (1, 2):
            near &= (plo[ax] <= hi[:, ax : ax + 1]) & (phi[ax] >= lo[:, ax : ax + 1])
        keep = [
            (name, box)
            for name, box in self.keep_out_boxes.items()
            if np.any(np.all(box[0] <= hi, axis=1) & np.all(box[1] >= lo, axis=1))
        ]
        low = lo[:, 2] <= self.ground_z - tol_r
        pa, pb = table.pair_a, table.pair_b
        meet = np.all(lo[pa] <= hi[pb] + 1e-9, axis=1) & np.all(lo[pb] <= hi[pa] + 1e-9, axis=1)
        placed_any = near.any(axis=1)
        moved = np.zeros(len(table.rows), dtype=bool)

        def obj(i: int) -> CollisionObject:
            o = table.rows[i][3]
            if not moved[i]:
                set_pose(o, poses[i])
                moved[i] = True
            return o

        hits: list[Collision] = []

        def done() -> bool:
            return stop_at_first and bool(hits)

        tol_g = min(tol_r, self.config.grasp_tolerance)
        for i, (r_i, s_i, name, _) in enumerate(table.rows):
            if placed_any[i]:
                # A tool backing off the part it has placed goes no deeper into it than it
                # may into a part in hand.
                tol_i = tol_g if s_i.name in r_i.tool_shapes else tol_r
                for k in idx[near[i]]:
                    c = self._collide(
                        name, obj(i), self._static_names[k], self._static_obj(k), tol_i
                    )
                    if c is not None:
                        hits.append(c)
                        if done():
                            break
            for kname, box in keep:
                if done():
                    break
                if np.all(box[0] <= hi[i]) and np.all(box[1] >= lo[i]):
                    c = self._collide(name, obj(i), kname, self._static[kname], tol_r)
                    if c is not None:
                        hits.append(c)
            if done():
                break
            if low[i] and table.touches_ground[i]:
                c = self._collide(name, obj(i), GROUND_NAME, self._ground, tol_r)
                if c is not None:
                    hits.append(c)
                    if done():
                        break
        if not done():
            for j in np.flatnonzero(meet):
                a, b = int(pa[j]), int(pb[j])
                c = self._collide(table.rows[a][2], obj(a), table.rows[b][2], obj(b), tol_r)
                if c is not None:
                    hits.append(c)
                    if done():
                        break
        for n, m in enumerate(held):
            if done():
                break
            hits += self._static_hits(m, stop_at_first)
            if done():
                break
            hits += self._ground_hit(m)
            near_m = np.all(lo <= m.aabb[1] + 1e-9, axis=1) & np.all(hi >= m.aabb[0] - 1e-9, axis=1)
            tol = min(tol_r, m.tolerance)
            for j in np.flatnonzero(near_m):
                if done():
                    break
                r, s, name, _ = table.rows[j]
                # A tool touches what it takes or holds, it does not go into it (by the grasp
                # tolerance); nothing else of a robot touches an element in hand.
                tol_j = self.config.grasp_tolerance if s.name in r.tool_shapes else tol
                c = self._collide(name, obj(int(j)), m.name, m.obj, tol_j)
                if c is not None:
                    hits.append(c)
            for o in held[n + 1 :]:
                if done():
                    break
                hits += self._pair_hit(m, o)
        return Validity(not hits and not limits, tuple(hits), tuple(limits))

    def first_invalid(self, q: Mapping[str, Array], held: Mapping[str, Held]) -> int:
        """The first of M states that :meth:`check` calls invalid (stopping at the first
        collision), or -1 when all are valid; ``q`` maps agents to (M, n_dof) configurations
        and every state holds ``held``.

        This is the check of a whole motion (the sampler's motion validator): the forward
        kinematics, the shapes' and the held element's boxes and every box test run for all M
        states in a few numpy operations; coal's exact query then runs state by state, in
        order, only on the pairs whose boxes meet.
        """
        m = len(next(iter(q.values())))
        fleet = self.fleet
        bad = np.zeros(m, dtype=bool)
        bodies = {}
        for r in fleet.robots:
            if r.name in q:
                Q = np.asarray(q[r.name], dtype=float)
                outside = (np.asarray(r.lower) - 1e-6 > Q) | (np.asarray(r.upper) + 1e-6 < Q)
                bad |= np.any(outside, axis=1)
                bodies[r.name] = r.kinematics.body_poses_many(Q)
            else:
                one = r.kinematics.body_poses(np.asarray(r.home, dtype=float))
                bodies[r.name] = np.broadcast_to(one, (m, *one.shape))
        by_element: dict[str, list[tuple[Robot, Held]]] = {}
        for name, h in held.items():
            by_element.setdefault(h.element, []).append((fleet.robot(name), h))
        if len(by_element) > 1:  # two elements in hand (never in a plan's phases): one by one
            for i in range(m):
                qi = {a: np.asarray(v)[i] for a, v in q.items()}
                if not self.check(State(qi, held), stop_at_first=True).valid:
                    return i
            return -1
        table = self._shapes
        poses, lo, hi = table.poses_many(bodies)
        tol_r = self.config.penetration_tolerance
        idx, plo, phi = self._placed_boxes()
        near = (plo[0] <= hi[:, :, 0:1]) & (phi[0] >= lo[:, :, 0:1])  # (M, S, P)
        for ax in (1, 2):
            near &= (plo[ax] <= hi[:, :, ax : ax + 1]) & (phi[ax] >= lo[:, :, ax : ax + 1])
        keep_names = list(self.keep_out_boxes)
        if keep_names:
            klo = np.stack([self.keep_out_boxes[k][0] for k in keep_names])  # (K, 3)
            khi = np.stack([self.keep_out_boxes[k][1] for k in keep_names])
            keep = np.all(klo <= hi[:, :, None], axis=3) & np.all(khi >= lo[:, :, None], axis=3)
        else:
            keep = np.zeros((m, len(table.rows), 0), dtype=bool)
        ground = (lo[:, :, 2] <= self.ground_z - tol_r) & table.touches_ground
        pa, pb = table.pair_a, table.pair_b
        meet = np.all(lo[:, pa] <= hi[:, pb] + 1e-9, axis=2)
        meet &= np.all(lo[:, pb] <= hi[:, pa] + 1e-9, axis=2)
        candidates = bad | near.any(axis=(1, 2)) | keep.any(axis=(1, 2)) | ground.any(axis=1)
        candidates |= meet.any(axis=1)
        element = None
        if by_element:
            (eid, holders), *_ = by_element.items()
            r0, h0 = holders[0]
            T_e = bodies[r0.name][:, r0.tool_link] @ r0.T_link_tool @ h0.T_tool_element
            V = T_e[:, :3, :3] @ self.hulls[eid].vertices.T + T_e[:, :3, 3:]  # (M, 3, n_v)
            elo, ehi = V.min(axis=2), V.max(axis=2)  # (M, 3)
            T_target = self.design.element(eid).T_world_element
            at_target = (
                np.abs(T_e[:, :3, 3] - T_target[:3, 3]).max(axis=1) <= TARGET_TOLERANCE
            ) & (np.abs(T_e[:, :3, :3] - T_target[:3, :3]).max(axis=(1, 2)) <= TARGET_TOLERANCE)
            own = self._index[eid]
            e_near = (plo[0] <= ehi[:, 0:1]) & (phi[0] >= elo[:, 0:1])  # (M, P)
            for ax in (1, 2):
                e_near &= (plo[ax] <= ehi[:, ax : ax + 1]) & (phi[ax] >= elo[:, ax : ax + 1])
            e_near &= (idx != own) & ~at_target[:, None]  # at its target: keep-outs only
            e_keep = (
                np.all(klo <= ehi[:, None], axis=2) & np.all(khi >= elo[:, None], axis=2)
                if keep_names
                else np.zeros((m, 0), dtype=bool)
            )
            tol_e = self.config.element_tolerance
            e_ground = elo[:, 2] <= self.ground_z - tol_e
            tool = np.array([sh.name in r.tool_shapes for r, sh, *_ in table.rows], dtype=bool)
            e_shape = np.all(lo <= ehi[:, None] + 1e-9, axis=2)
            e_shape &= np.all(hi >= elo[:, None] - 1e-9, axis=2)  # (M, S)
            # A holder's tool shape on its tool's body keeps its pose to the element it holds
            # in every state: one query answers for all of them.
            names = {r.name for r, _ in holders}
            eobj = self._held_objs[eid]
            for n_s, (r, sh, _, obj) in enumerate(table.rows):
                if (
                    r.name in names
                    and tool[n_s]
                    and sh.link == r.tool_link
                    and e_shape[:, n_s].any()
                ):
                    set_pose(obj, poses[0, n_s])
                    set_pose(eobj, T_e[0])
                    if collides(obj, eobj, collision_request(self.config.grasp_tolerance)):
                        return 0
                    e_shape[:, n_s] = False
            candidates |= e_near.any(axis=1) | e_keep.any(axis=1) | e_ground | e_shape.any(axis=1)
            element = (eid, self._held_objs[eid], min(tol_r, tol_e), tol_e)
        rows = table.rows
        req_r = collision_request(tol_r)
        req_t = collision_request(min(tol_r, self.config.grasp_tolerance))
        tool_rows = [sh.name in r.tool_shapes for r, sh, *_ in rows]
        used = near.any(axis=2) | keep.any(axis=2) | ground  # (M, S): shapes with a pair
        ends = np.zeros((len(pa), len(rows)))
        ends[np.arange(len(pa)), pa] = ends[np.arange(len(pa)), pb] = 1.0
        used |= (meet @ ends) > 0  # both shapes of every pair whose boxes meet
        if element is not None:
            used |= e_shape
        for i in map(int, np.flatnonzero(candidates)):
            if bad[i]:
                return i
            for s in np.flatnonzero(used[i]):
                set_pose(rows[s][3], poses[i, s])
            for s, k in zip(*np.nonzero(near[i]), strict=True):
                req = req_t if tool_rows[s] else req_r
                if collides(rows[s][3], self._static_obj(int(idx[k])), req):
                    return i
            for s, k in zip(*np.nonzero(keep[i]), strict=True):
                if collides(rows[s][3], self._static[keep_names[k]], req_r):
                    return i
            for s in np.flatnonzero(ground[i]):
                if collides(rows[s][3], self._ground, req_r):
                    return i
            for j in np.flatnonzero(meet[i]):
                if collides(rows[pa[j]][3], rows[pb[j]][3], req_r):
                    return i
            if element is None:
                continue
            eid, eobj, tol_shape, tol_e = element
            set_pose(eobj, T_e[i])
            req_e = collision_request(tol_e)
            for k in np.flatnonzero(e_near[i]):
                if collides(eobj, self._static_obj(int(idx[k])), req_e):
                    return i
            for k in np.flatnonzero(e_keep[i]):
                if collides(eobj, self._static[keep_names[k]], req_e):
                    return i
            if e_ground[i] and collides(eobj, self._ground, req_e):
                return i
            req_s = collision_request(tol_shape)
            req_g = collision_request(self.config.grasp_tolerance)
            for s in np.flatnonzero(e_shape[i]):
                if collides(rows[s][3], eobj, req_g if tool[s] else req_s):
                    return i
        return -1

    def _placed_boxes(self) -> tuple[NDArray[np.int64], Array, Array]:
        """Indices of the placed elements and their boxes' lower and upper corners (3, P)."""
        if self._placed_cache is None:
            idx = np.flatnonzero(self._placed)
            boxes = self._boxes[idx]
            self._placed_cache = (
                idx,
                np.ascontiguousarray(boxes[:, 0].T),
                np.ascontiguousarray(boxes[:, 1].T),
            )
        return self._placed_cache

    def _static_obj(self, k: int) -> CollisionObject:
        return self._static[self._static_names[k]]

    def _held_list(self, state: State, bodies: Mapping[str, Array]) -> list[_Moving]:
        """The held elements of a state as moving objects (coal transforms set)."""
        by_element: dict[str, list[tuple[Robot, Held]]] = {}
        for name, h in state.held.items():
            by_element.setdefault(h.element, []).append((self.fleet.robot(name), h))
        out = []
        for eid, holders in by_element.items():
            r0, h0 = holders[0]
            T = bodies[r0.name][r0.tool_link] @ r0.T_link_tool @ h0.T_tool_element
            out.append(self._held(eid, T, tuple(r for r, _ in holders)))
        return out

    def distance(self, state: State) -> Distance:
        """The closest pair of the state (signed: negative when penetrating)."""
        best = Distance(math.inf, "", "", np.zeros(3), np.zeros(3))
        for m, other in self._pairs(self._moving(state)):
            if other is None:
                d = self._static_distance(m)
            elif isinstance(other, str):
                d = self._distance(m.name, m.obj, GROUND_NAME, self._ground)
            else:
                d = self._distance(m.name, m.obj, other.name, other.obj)
            if d is not None and d.distance < best.distance:
                best = d
        return best

    def segment(self, a: State, b: State, resolution: float | None = None) -> SegmentCheck:
        """Is the straight joint-space segment from ``a`` to ``b`` valid at ``resolution``?

        Both ends must hold the same elements with the same grasps; the states checked are
        spaced so no joint moves more than ``resolution`` (m or rad) between two of them.
        """
        step = resolution or self.config.segment_resolution
        names = sorted(set(a.q) | set(b.q))
        qa = {n: np.asarray(a.q.get(n, self.fleet.robot(n).home), dtype=float) for n in names}
        qb = {n: np.asarray(b.q.get(n, self.fleet.robot(n).home), dtype=float) for n in names}
        span = max((float(np.max(np.abs(qb[n] - qa[n]))) for n in names), default=0.0)
        n_steps = max(1, math.ceil(span / step))
        for i in range(n_steps + 1):
            t = i / n_steps
            q = {n: (1 - t) * qa[n] + t * qb[n] for n in names}
            v = self.check(State(q, a.held), stop_at_first=True)
            if not v.valid:
                return SegmentCheck(False, i + 1, t, q, v)
        return SegmentCheck(True, n_steps + 1)

    def element_check(self, element_id: str, T_world_element: Array) -> Validity:
        """Is an element at a pose free of the placed elements, keep-outs and the ground?

        At its own target pose only keep-outs and the ground count (see ``TARGET_TOLERANCE``).
        """
        m = self._held(element_id, T_world_element, ())
        hits = self._static_hits(m, False) + self._ground_hit(m)
        return Validity(not hits, tuple(hits))

    def element_site_check(self, element_id: str, T_world_element: Array) -> Validity:
        """Is an element at a pose free of the keep-outs and the ground? (The placed elements
        are not looked at: :meth:`element_check` for those.)"""
        m = self._held(element_id, T_world_element, ())
        hits = self._ground_hit(m)
        for name, box in self.keep_out_boxes.items():
            if np.all(box[0] <= m.aabb[1]) and np.all(box[1] >= m.aabb[0]):
                c = self._collide(m.name, m.obj, name, self._static[name], m.tolerance)
                if c is not None:
                    hits.append(c)
        return Validity(not hits, tuple(hits))

    def hull_hits(
        self, element_id: str, T_world_element: Array, others: Iterable[str]
    ) -> list[str]:
        """Of ``others`` (elements, placed or not, at their targets), those whose hull the
        element's hull at a pose penetrates deeper than the element tolerance."""
        obj = self._held_objs[element_id]
        set_pose(obj, T_world_element)
        req = collision_request(self.config.element_tolerance)
        return [o for o in others if collides(obj, self._static[f"element:{o}"], req)]

    # ---- internals -----------------------------------------------------------------------

    def _held(self, eid: str, T: Array, holders: tuple[Robot, ...]) -> _Moving:
        T_target = self.design.element(eid).T_world_element
        at_target = bool(
            np.abs(T[:3, 3] - T_target[:3, 3]).max() <= TARGET_TOLERANCE
            and np.abs(T[:3, :3] - T_target[:3, :3]).max() <= TARGET_TOLERANCE
        )
        obj = self._held_objs[eid]
        place(obj, T)
        box = self.hulls[eid].vertices @ T[:3, :3].T + T[:3, 3]
        return _Moving(
            f"held:{eid}",
            obj,
            self.config.element_tolerance,
            element=eid,
            holders=holders,
            aabb=np.stack([box.min(axis=0), box.max(axis=0)]),
            at_target=at_target,
        )

    def _moving(self, state: State) -> list[_Moving]:
        out: list[_Moving] = []
        tools: dict[str, Array] = {}
        for r in self.fleet.robots:
            q = np.asarray(state.q.get(r.name, r.home), dtype=float)
            bodies = r.kinematics.body_poses(q)
            for s in r.shapes:
                T = bodies[s.link] @ s.T_link_shape
                obj = self._robot_objs[(r.name, s.name)]
                place(obj, T)
                out.append(
                    _Moving(
                        f"{r.name}/{s.name}",
                        obj,
                        self.config.penetration_tolerance,
                        robot=r,
                        shape=s,
                        aabb=aabb(obj),
                    )
                )
            tools[r.name] = bodies[r.tool_link] @ r.T_link_tool
        by_element: dict[str, list[tuple[Robot, Held]]] = {}
        for name, h in state.held.items():
            by_element.setdefault(h.element, []).append((self.fleet.robot(name), h))
        for eid, holders in by_element.items():
            r0, h0 = holders[0]
            T = tools[r0.name] @ h0.T_tool_element
            out.append(self._held(eid, T, tuple(r for r, _ in holders)))
        return out

    def _pairs(self, moving: list[_Moving]) -> list[tuple[_Moving, _Moving | str | None]]:
        """Every pair to check: (m, None) = m vs static world, (m, '@ground'), (m, other)."""
        pairs: list[tuple[_Moving, _Moving | str | None]] = []
        for i, m in enumerate(moving):
            pairs.append((m, None))
            if not (
                m.robot is not None
                and m.shape is not None
                and allowed(m.robot, m.shape.name, GROUND_NAME)
            ):
                pairs.append((m, GROUND_NAME))
            for o in moving[i + 1 :]:
                if not self._exempt(m, o):
                    pairs.append((m, o))
        return pairs

    @staticmethod
    def _exempt(a: _Moving, b: _Moving) -> bool:
        if a.robot is not None and b.robot is not None:
            assert a.shape is not None and b.shape is not None
            return shapes_exempt(a.robot, a.shape, b.robot, b.shape)
        if a.element is not None and b.element is not None:
            return False
        shape_side, held = (a, b) if a.robot is not None else (b, a)
        assert shape_side.robot is not None and shape_side.shape is not None
        return holds_with(shape_side.robot, shape_side.shape, held.holders)

    def _static_hits(self, m: _Moving, stop_at_first: bool) -> list[Collision]:
        if m.at_target:
            # Where the design puts it, an element only meets keep-out zones: its neighbours
            # were checked against it by the design loader with the real meshes, and their
            # hulls may overlap where the elements are not convex.
            out = []
            for name in self._static_candidates(m, 0.0):
                if name.startswith("keep-out:"):
                    c = self._collide(m.name, m.obj, name, self._static[name], m.tolerance)
                    if c is not None:
                        out.append(c)
            return out
        out = []
        for name in self._static_candidates(m, 0.0):  # the placed boxes and keep-outs it meets
            c = self._collide(m.name, m.obj, name, self._static[name], m.tolerance)
            if c is not None:
                out.append(c)
                if stop_at_first:
                    break
        return out

    def _static_candidates(self, m: _Moving, grow: float) -> list[str]:
        names = [
            self._static_names[i]
            for i in self._candidates(m.aabb, grow)
            if self._ids[i] != m.element
        ]
        for name, box in self.keep_out_boxes.items():
            if np.all(box[0] <= m.aabb[1] + grow) and np.all(box[1] >= m.aabb[0] - grow):
                names.append(name)
        return names

    def _candidates(self, box: Array, grow: float) -> NDArray[np.int64]:
        ok = self._placed & np.all(self._boxes[:, 0] <= box[1] + grow, axis=1)
        ok &= np.all(self._boxes[:, 1] >= box[0] - grow, axis=1)
        return np.flatnonzero(ok)

    def _ground_hit(self, m: _Moving) -> list[Collision]:
        if m.aabb[0, 2] > self.ground_z - m.tolerance:
            return []
        c = self._collide(m.name, m.obj, GROUND_NAME, self._ground, m.tolerance)
        return [] if c is None else [c]

    def _pair_hit(self, a: _Moving, b: _Moving) -> list[Collision]:
        tol = (
            max(a.tolerance, b.tolerance)
            if a.element and b.element
            else min(a.tolerance, b.tolerance)
        )
        if np.any(a.aabb[0] > b.aabb[1] + 1e-9) or np.any(b.aabb[0] > a.aabb[1] + 1e-9):
            return []
        c = self._collide(a.name, a.obj, b.name, b.obj, tol)
        return [] if c is None else [c]

    def _collide(
        self, na: str, oa: CollisionObject, nb: str, ob: CollisionObject, tol: float
    ) -> Collision | None:
        if not collides(oa, ob, collision_request(tol)):
            return None
        d = self._distance(na, oa, nb, ob)
        assert d is not None
        return Collision(na, nb, d.distance, d.point_a, d.point_b)

    def _distance(
        self, na: str, oa: CollisionObject, nb: str, ob: CollisionObject
    ) -> Distance | None:
        d, point_a, point_b = nearest(oa, ob)
        return Distance(d, na, nb, point_a, point_b)

    def _static_distance(self, m: _Moving) -> Distance | None:
        if len(self._manager) == 0:
            return None
        d_min = self._manager.min_distance(m.obj)
        best: Distance | None = None
        for name in self._static_candidates(m, max(d_min, 0.0) + 1e-6):
            d = self._distance(m.name, m.obj, name, self._static[name])
            if d is not None and (best is None or d.distance < best.distance):
                best = d
        return best
