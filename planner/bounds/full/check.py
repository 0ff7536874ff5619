"""P_full's exact check of a path (paper §III-B: g_path ≤ 0 of eq. (1) on the continuous path,
and of eq. (4) for P_RRT's sampler, §IV-D).

Owns :class:`PathChecker` and :class:`PathHit`. Every path is checked exactly: the collision
world of :mod:`planner.scene`, held elements against placed ones re-checked with their meshes,
at states ``check_step`` apart, skipped by conservative advancement where a clearance bound
(:meth:`planner.bounds.full.distances._Distances.clearance`) shows them free. A tool may
overlap what it touches at a phase's end while it stays in contact with it next to that end,
the replay's rule (:mod:`planner.contact_rules`); into an element (the one it takes, holds or
lets go) no deeper than the grasp tolerance (``SceneConfig.grasp_tolerance``), unless it is
deeper at that end already. P_RRT's state and motion validity are this check's.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from planner.bounds.full.constants import MOTION_CHUNK
from planner.bounds.full.distances import _Distances
from planner.bounds.full.phases import Phase
from planner.contact_rules import CONTACT_SLACK, contact_run, tool_distance
from planner.meshes import ElementMeshes, primitive_geometry, shape_box_corners
from planner.problem import BoundProblem
from planner.sampling import interpolate, robot_points
from planner.scene import Held, State

Array = NDArray[np.float64]

#: A colliding pair of one state: (body a, body b) → depth (m).
Hits = dict[tuple[str, str], float]


@dataclass(frozen=True)
class PathHit:
    """A collision the exact check found on a path.

    Attributes:
        index: index of the state in the checked (densified) path.
        time: its time (s from the phase start).
        pairs: the colliding bodies and their depths (m).
    """

    index: int
    time: float
    pairs: Mapping[tuple[str, str], float]


def _state_bytes(q: Mapping[str, Array]) -> bytes:
    """A configuration of all agents as bytes (a cache key)."""
    return b"".join(np.asarray(q[a], dtype=float).tobytes() for a in sorted(q))


class PathChecker:
    """Exact validity of states and paths of a phase: the collision world (:mod:`planner.scene`)
    plus the element's mesh where the scene's hulls are too coarse.

    Held elements against placed ones are re-checked with both meshes (:class:`planner.meshes.
    ElementMeshes`): hulls of neighbouring elements overlap where the elements are not convex,
    so the scene would reject every state close to the target. The element waiting at the stock
    is not in the scene; its mesh is checked against the robots here.
    """

    def __init__(self, problem: BoundProblem, meshes: ElementMeshes, distances: _Distances) -> None:
        """A checker of one subgoal's world."""
        self.problem = problem
        self.distances = distances
        self.scene = problem.scene
        self.fleet = problem.fleet
        self.meshes = meshes
        self._points = robot_points(self.fleet)
        shapes = [(r.name, s) for r in self.fleet.robots for s in r.shapes]
        self._geoms = {(n, s.name): primitive_geometry(s) for n, s in shapes}
        self._corners = {(n, s.name): shape_box_corners(s) for n, s in shapes}
        self._contacts: dict[
            tuple[int, str, bytes, bytes],
            tuple[dict[tuple[str, str], Literal["start", "end"]], dict[tuple[str, str], float]],
        ] = {}
        self._lever_cache: dict[str, dict[str, Array]] = {}

    def _levers(self, phase: Phase) -> dict[str, Array]:
        """agent → (n_dof,) bounds on how far a point of the agent or what it holds moves per
        unit of each joint (1 for prismatic joints; for revolute ones the largest distance any
        such point can have from the axis: link offsets, prismatic travel, shape extents and
        the held element's size along the chain)."""
        key = phase.element
        if key not in self._lever_cache:
            eid = phase.element
            e_reach = float(np.max(np.linalg.norm(self.meshes.corners(eid), axis=1)))
            out = {}
            for r in self.fleet.robots:
                n = r.n_dof
                link = np.array(
                    [np.linalg.norm(r.model.jointPlacements[i + 1].translation) for i in range(n)]
                )
                travel = np.array(
                    [
                        max(abs(lo), abs(hi)) if k == "prismatic" else 0.0
                        for k, lo, hi in zip(r.joint_kinds, r.lower, r.upper, strict=True)
                    ]
                )
                shape_reach = np.zeros(n + 1)  # by body
                for sh in r.shapes:
                    c = self._corners[(r.name, sh.name)]
                    shape_reach[sh.link] = max(
                        shape_reach[sh.link], float(np.max(np.linalg.norm(c, axis=1)))
                    )
                tool = float(np.linalg.norm(r.T_link_tool[:3, 3])) + e_reach + 0.1
                lev = np.ones(n)
                for j, kind in enumerate(r.joint_kinds):
                    if kind != "revolute":
                        continue
                    chain = float(np.sum(link[j + 1 :]) + np.sum(travel[j + 1 :]))
                    distal = max(
                        float(np.max(shape_reach[j + 1 :])), tool if r.tool_link > j else 0.0
                    )
                    lev[j] = chain + distal
                out[r.name] = lev
            self._lever_cache[key] = out
        return self._lever_cache[key]

    def state_hits(self, phase: Phase, q: Mapping[str, Array]) -> Hits:
        """Every pair colliding beyond its tolerance at configuration ``q``, and joint limits."""
        held = {}
        if phase.holder is not None and phase.grasp is not None:
            held[phase.holder] = Held(phase.element, phase.grasp)
        v = self.scene.check(State(q, held))
        out: Hits = {}
        for words in v.limit_violations:
            out[("limits", words)] = 0.0
        T_e = phase.element_pose(q, self.fleet)
        tol_e = self.scene.config.element_tolerance
        for c in v.collisions:
            if c.a.startswith("held:") and c.b.startswith("element:"):
                other = c.b.split(":", 1)[1]
                T_o = self.problem.design.element(other).T_world_element
                d = self.meshes.element_pair(phase.element, T_e, other, T_o, tol_e, precise=False)
                if d is None:
                    continue
                out[(c.a, c.b)] = d
                continue
            out[(c.a, c.b)] = -c.distance
        if phase.T_static is not None:
            out.update(self._stock_hits(phase, q))
        return out

    def _stock_hits(self, phase: Phase, q: Mapping[str, Array]) -> Hits:
        assert phase.T_static is not None
        out: Hits = {}
        tol = self.scene.config.penetration_tolerance
        V = self.meshes.corners(phase.element) @ phase.T_static[:3, :3].T + phase.T_static[:3, 3]
        lo, hi = V.min(axis=0), V.max(axis=0)
        for r in self.fleet.robots:
            bodies = r.kinematics.body_poses(q[r.name])
            for s in r.shapes:
                T_link = bodies[s.link]
                C = self._corners[(r.name, s.name)] @ T_link[:3, :3].T + T_link[:3, 3]
                if np.any(C.min(axis=0) > hi) or np.any(C.max(axis=0) < lo):
                    continue
                T = T_link @ s.T_link_shape
                geom = self._geoms[(r.name, s.name)]
                # A tool takes the element, it does not go into it (the grasp tolerance).
                tol_s = self.scene.config.grasp_tolerance if s.name in r.tool_shapes else tol
                d = self.meshes.shape_element(geom, T, phase.element, phase.T_static, tol_s)
                if d is not None:
                    out[(f"{r.name}/{s.name}", f"stock:{phase.element}")] = d
        return out

    def _tool_pairs_at(self, phase: Phase, q: Mapping[str, Array]) -> dict[tuple[str, str], float]:
        tools = {f"{r.name}/{s}" for r in self.fleet.robots for s in r.tool_shapes}
        return {p: d for p, d in self.state_hits(phase, q).items() if p[0] in tools}

    def contacts(self, phase: Phase) -> dict[tuple[str, str], Literal["start", "end"]]:
        """Tool pairs in contact at the phase's ends: the element it takes or lets go, and
        anything else a tool touches (overlapping) at the fixed start or end configuration."""
        return self._contacts_and_depths(phase)[0]

    def _contacts_and_depths(
        self, phase: Phase
    ) -> tuple[dict[tuple[str, str], Literal["start", "end"]], dict[tuple[str, str], float]]:
        """:meth:`contacts`, and how deep (m) each pair overlaps at its end (0: touching)."""
        key = (phase.k, phase.element, _state_bytes(phase.q0), _state_bytes(phase.q1))
        found = self._contacts.get(key)
        if found is None:
            at_start = self._tool_pairs_at(phase, phase.q0)
            at_end = self._tool_pairs_at(phase, phase.q1)
            ends: dict[tuple[str, str], Literal["start", "end"]] = {p: "start" for p in at_start}
            ends |= {p: "end" for p in at_end}
            for agent, eid, end in phase.contacts:
                for s in self.fleet.robot(agent).tool_shapes:
                    for prefix in ("held", "stock", "element"):
                        ends[(f"{agent}/{s}", f"{prefix}:{eid}")] = end
            # A pair in contact at both ends (a tool that touches the same thing throughout)
            # takes the deeper of the two.
            depths = {p: max(at_start.get(p, 0.0), at_end.get(p, 0.0)) for p in ends}
            found = self._contacts[key] = (ends, depths)
        return found

    def valid(self, phase: Phase, q: Mapping[str, Array]) -> bool:
        """Is the state valid (for a sampler: contacts at the phase's ends are exempt)?"""
        held = {}
        if phase.holder is not None and phase.grasp is not None:
            held[phase.holder] = Held(phase.element, phase.grasp)
        quick = self.scene.check(State(q, held), stop_at_first=True)
        if quick.valid and phase.T_static is None:
            return True  # the common case, at a fraction of the full query's cost
        return self._valid_exactly(phase, q)

    def _valid_exactly(self, phase: Phase, q: Mapping[str, Array]) -> bool:
        """:meth:`valid` by the full query, for a state the quick one rejected (or any state
        of a phase with the element at the stock)."""
        hits = self.state_hits(phase, q)
        if not hits:
            return True
        # A tool may overlap what it touches at an end no deeper than it does there (and
        # CONTACT_SLACK), as in the exact check: not a gripper through the element it takes.
        contacts, depths = self._contacts_and_depths(phase)
        return all(
            p in contacts and d <= self._allowed(phase, p, depths[p]) for p, d in hits.items()
        )

    def valid_motion(self, phase: Phase, q: Mapping[str, Array]) -> bool:
        """Are all M states ``q`` (agent → (M, n_dof), every agent of the phase) valid, as
        :meth:`valid` one by one? The scene checks them at once; a state it rejects is asked
        again alone (a contact at the phase's ends may be exempt), and the rest after it."""
        m = len(next(iter(q.values())))
        if phase.T_static is not None:  # the element at the stock: every state the full way
            return all(self.valid(phase, {a: v[i] for a, v in q.items()}) for i in range(m))
        held = {}
        if phase.holder is not None and phase.grasp is not None:
            held[phase.holder] = Held(phase.element, phase.grasp)
        start = 0
        while start < m:  # in chunks: a motion that fails early is not checked to its end
            stop = min(m, start + MOTION_CHUNK)
            i = self.scene.first_invalid({a: v[start:stop] for a, v in q.items()}, held)
            if i < 0:
                start = stop
                continue
            if not self._valid_exactly(phase, {a: v[start + i] for a, v in q.items()}):
                return False
            start += i + 1
        return True

    def check(
        self, phase: Phase, t: Array, q: Mapping[str, Array], step: float, *, first: bool = False
    ) -> tuple[list[PathHit], int]:
        """Check a path of a phase exactly at states ``step`` apart (m of point motion).

        A tool may overlap what it touches at an end while it stays in contact with it next to
        that end (see :mod:`planner.verify`). Returns the hits and the number of states checked;
        with ``first``, stops at the first state that certainly fails (a pair that is no contact
        of the phase's ends, or a start contact after it let go).
        """
        names = list(q)
        lever = self._levers(phase)
        # How far any point may move between two samples: joint steps times lever arms (a
        # rigorous bound for the rotations too); states are spaced ``step`` by that bound.
        seg = sum(np.abs(np.diff(q[a], axis=0)) @ lever[a] for a in names)
        counts = np.maximum(1, np.ceil(seg / step).astype(int))
        td = np.concatenate(
            [t[i] + (t[i + 1] - t[i]) * np.arange(c) / c for i, c in enumerate(counts)] + [t[-1:]]
        )
        qd = {a: interpolate(td, t, q[a]) for a in names}
        m = len(td)
        states = [{a: qd[a][i] for a in names} for i in range(m)]
        moved = np.concatenate(
            [[0.0], np.cumsum(sum(np.abs(np.diff(qd[a], axis=0)) @ lever[a] for a in names))]
        )
        hits: list[Hits] = [{} for _ in range(m)]
        start_runs: dict[tuple[str, str], int] = {}  # pair → last state of its start run
        checked = 0
        i = 0
        while i < m:
            # The clearance d bounds the distance of every pair the scene checks whose distance
            # can change in the phase (hulls ⊇ meshes, the robots' primitives): with d ≥ 0 the
            # state is valid, and — conservative advancement — no point moving less than d/2
            # (two bodies may close in on each other) can make contact, so the states up to
            # there are valid too. Only where d < 0 (touching, or hulls of neighbours
            # overlapping) does the exact query run; and at the two ends, for what is static.
            d = self.distances.clearance(phase, states[i], self.fleet)
            checked += 1
            if d < 0 or i in (0, m - 1):
                hits[i] = self.state_hits(phase, states[i])
                if first and hits[i]:
                    contacts = self.contacts(phase)
                    for p in hits[i]:
                        end = contacts.get(p)
                        if end == "start" and p not in start_runs:
                            limit = self._contact_limit(phase, states[0], p)
                            start_runs[p] = contact_run(
                                0, 1, m, partial(self._in_contact, phase, states, p, limit)
                            )[-1]
                        held_on = end == "start" and i <= start_runs[p]
                        if end != "end" and not held_on:
                            return [PathHit(i, float(td[i]), hits[i])], checked
            j = int(np.searchsorted(moved, moved[i] + max(d, 0.0) / 2, side="right")) - 1
            i = max(i + 1, min(j, m - 1))
        contacts = self.contacts(phase)
        for end, origin, direction in (("start", 0, 1), ("end", len(td) - 1, -1)):
            for p in [p for p, e in contacts.items() if e == end]:
                limit = self._contact_limit(phase, states[origin], p)
                in_contact = partial(self._in_contact, phase, states, p, limit)
                for i in contact_run(origin, direction, m, in_contact):
                    hits[i].pop(p, None)
        out = [PathHit(i, float(td[i]), h) for i, h in enumerate(hits) if h]
        return out, checked

    def _in_contact(
        self,
        phase: Phase,
        states: Sequence[Mapping[str, Array]],
        p: tuple[str, str],
        limit: float,
        i: int,
    ) -> bool:
        """Is the tool of pair ``p``, in contact at one of the phase's ends, still in contact
        at state ``i``? The replay's rule (``planner.verify``) on the same measure, the exact
        signed distance of the tool from the element's mesh: within the touch band, and
        overlapping no deeper than ``limit`` (:meth:`_contact_limit`) — a gripper that cuts
        through the element on its way to the face it takes it by is colliding, however
        contiguous the run."""
        d = self._tool_gap(phase, states[i], p)
        return d is not None and d <= self.scene.config.penetration_tolerance and -d <= limit

    def _contact_limit(self, phase: Phase, q: Mapping[str, Array], p: tuple[str, str]) -> float:
        """How deep (m) the tool of pair ``p`` may overlap its element on a contact run from
        the end state ``q``: as deep as there and half of ``CONTACT_SLACK`` more; into the
        element the phase takes or lets go, as deep as there or the grasp tolerance, and no
        deeper (a tool touches what it holds, it does not go into it)."""
        d0 = self._tool_gap(phase, q, p)
        depth = max(0.0, -(d0 if d0 is not None else 0.0))
        if self._own(phase, p):
            return max(depth, self.scene.config.grasp_tolerance)
        return depth + CONTACT_SLACK / 2

    def _allowed(self, phase: Phase, p: tuple[str, str], depth: float) -> float:
        """How deep (m) pair ``p``, in contact at an end ``depth`` deep, may overlap in the
        phase (:meth:`_contact_limit`'s rule for a sampler's state)."""
        if self._own(phase, p):
            return max(depth, self.scene.config.grasp_tolerance)
        return depth + CONTACT_SLACK

    @staticmethod
    def _own(phase: Phase, p: tuple[str, str]) -> bool:
        """Is ``p`` a tool against an element (what it takes, holds or lets go)? Contact
        pairs are tool pairs; the rest of their contacts are with keep-outs or the ground."""
        return p[1].partition(":")[0] in ("held", "stock", "element")

    def _tool_gap(self, phase: Phase, q: Mapping[str, Array], p: tuple[str, str]) -> float | None:
        """Signed distance (m) of pair ``p``'s tool from its element's mesh at ``q``; None
        for a pair that is no tool against an element."""
        robot, _, shape = p[0].partition("/")
        kind, _, eid = p[1].partition(":")
        if kind == "held":
            T_e = phase.element_pose(q, self.fleet)
        elif kind == "stock" and phase.T_static is not None:
            T_e = phase.T_static
        elif kind == "element":
            T_e = self.problem.design.element(eid).T_world_element
        else:
            return None
        geom, r = self._geoms.get((robot, shape)), self.fleet.robot(robot)
        if geom is None:
            return None
        return tool_distance(self.meshes, geom, r, shape, q[robot], eid, T_e)
