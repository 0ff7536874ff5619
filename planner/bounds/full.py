"""P_full: the full path of both agents over the K phases of a skeleton (paper §III-B, eq. (1)).

The path of (1) discretised with n_t waypoints per phase, initialised from the switching
configurations x^seq of P_seq (§IV-F): squared accelerations (f_path), continuity, the modes of
Tables I–II (who holds the element, with the grasp P_seq found), and collision avoidance of
both robots, the crane's rope and the held element against the placed elements, keep-outs and
the ground and against each other.

Formulation choices (the reasons are in the comments where they matter):

* The switching configurations stay where P_seq put them. P_seq already satisfied the switch
  constraints (touch, stable grasps, postLift, preHandover, fitPose) and coal accepted them, so
  the grasps are numbers and every phase is a path between two fixed configurations — the
  problem P_RRT (eq. (4)) solves with a sampler. Each phase starts and ends at rest, so the
  whole path is C¹ (C² within phases) and the K phases are independent NLPs, one compiled
  NLP per set of moving agents (the waiting agent is a parameter).
* Collision avoidance is a half-space linearisation of the signed distance, re-planned between
  solves (as TrajOpt does): for each of the nearest (capsule, obstacle), (element, obstacle)
  and (capsule, element) pairs of a step, coal's nearest points give a plane with the obstacle
  behind it, and the capsule's axis ends — or the element's vertices — at the step's two
  waypoints *and half-way between* stay ``margin`` in front of it. The rows are linear in the
  points (no smoothing bias, no extra variables), a plane with all of them in front certifies
  the swept hull clear (exactly so for translations; for the rotations of a step, up to a
  quarter of the chord's sagitta), and IPOPT converges in tens of iterations.
* A pair closer than the margin at a fixed end (a tool touching the element it takes or lets
  go, an element beside its neighbours at its target) keeps, in the ``contact_steps`` steps
  next to that end, only the clearance it has there.
* When the straight line between the two switching configurations with the rest-to-rest time
  law — the unconstrained minimiser of the squared accelerations — passes the exact check, it is
  the solution and no NLP runs.

Every path is checked exactly (:class:`PathChecker`): the collision world of
:mod:`planner.scene`, held elements against placed ones re-checked with their meshes, at
states ``check_step`` apart, skipped by conservative advancement where a clearance bound shows
them free. A collision with a pair the NLP did not carry adds that pair and solves again from
the current iterate, KOMO's way of activating collision pairs.
"""

from __future__ import annotations

import logging
import math
import time
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Literal

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from planner.bounds.base import BoundFailure, BoundResult, BoundStatus, Deadline
from planner.bounds.detour import detour_vertices
from planner.bounds.route import footprint
from planner.config import PlannerConfig
from planner.design import Design
from planner.nlp import features as ft
from planner.nlp.construction import CapsuleDef, robot_capsules
from planner.nlp.instance import Polytope, pad_vertices
from planner.nlp.komo import AgentVars, KomoBuilder, KomoNlp
from planner.nlp.skeleton import ELEMENT_ACTIONS, ActionName
from planner.problem import BoundProblem
from planner.robots.fk import SymbolicKinematics
from planner.robots.fleet import GROUND_NAME, Fleet, Robot
from planner.scene import Collision, Held, State
from planner.verify import (
    CONTACT_SLACK,
    ElementMeshes,
    contact_run,
    interpolate,
    primitive_geometry,
    robot_points,
    shape_box_corners,
    tool_distance,
)

Array = NDArray[np.float64]
log = logging.getLogger(__name__)

#: Beyond this distance (m) from what moves, nothing is looked at by the clearance bound of
#: the exact check: a state that far from everything lets it skip 25 cm of motion at once.
CLEARANCE_HORIZON = 0.5

#: The agents that move in the phase ending with each action (the others wait, §V-B roles).
MOVING: dict[ActionName, tuple[str, ...]] = {
    "pick": ("crane",),
    "liftUp": ("crane",),
    "handover": ("crane", "mobile"),
    "place": ("mobile",),
}


@dataclass(frozen=True)
class FullConfig:
    """P_full's discretisation, NLP and exact check (lengths in m, times in s)."""

    steps: int = 10
    """n_t: waypoints per phase (the phase's end is the last)."""

    smooth_steps: int = 16
    """n_t of the smoothing solve that starts from an RRT path (§IV-F): RRT paths bend more.
    (At ``steps`` the compiled phase NLP would serve it, but on the pavilion's first 50
    elements 4 smoothing solves failed at 10 waypoints against 1 at 16.)"""

    margin: float = 0.02
    """Clearance (m) the NLP keeps between robots, held element and obstacles."""

    robot_slots: int = 8
    """(Capsule, obstacle) pairs per step and moving agent."""

    element_slots: int = 3
    """Obstacles per step the held element is kept clear of."""

    element_capsules: int = 4
    """Robot capsules per step kept clear of the element (held, or waiting at the stock)."""

    robot_pairs: int = 3
    """(Crane capsule, mobile capsule) pairs per step."""

    prefilter: float = 1.0
    """A pair enters a slot when its distance in the current iterate is below this (m)."""

    contact_steps: int = 4
    """Steps next to a fixed end in which a pair closer than ``margin`` at that end keeps only
    the clearance it has there (a touch, neighbours at the target). Four of ten: a part set
    down into a gap between placed neighbours is beside them for more than the last fifth of
    its descent (with two, the place phases of seg-026 and seg-093 of the pavilion's first 50
    were infeasible, for P_full and then for RRT-Connect in its 10 s; with four both solve)."""

    check_step: float = 0.02
    """The exact check's spacing: no robot or element point moves more than this (m) between
    two checked states."""

    max_refinements: int = 3
    """Re-solves per phase after the exact check found a pair the NLP did not carry."""

    ipopt_max_iter: int = 300
    """IPOPT's iteration limit per solve."""

    ipopt_max_time: float = 3.0
    """IPOPT's CPU-time limit per solve (s): CPU, not wall, so that a loaded machine (two
    cores shared by several processes) gives the same answers; the wall-time limit is four
    times that."""

    ipopt_tol: float = 1e-6
    """IPOPT's convergence and constraint-violation tolerance."""

    t_max: float = 30.0
    """Budget (s) of one call for all phases; a phase unsolved by then is infeasible."""

    compile_dir: str | None = None
    """Compile the phase NLPs of ``steps`` waypoints to machine code there (C, by the
    system's compiler; cached by the hash of their code, see :meth:`planner.nlp.komo.
    KomoBuilder.build`); None runs them in CasADi's virtual machine. Compiling takes ten
    minutes or more once per phase shape, so the rarely needed smoothing NLPs
    (``smooth_steps``) always run in the virtual machine."""

    ipopt_options: tuple[tuple[str, Any], ...] = ()
    """Further IPOPT options (name, value), e.g. (("mu_strategy", "adaptive"),)."""

    collision_curvature: bool = True
    """Give IPOPT the curvature of the clearance rows (half-spaces, crane against mobile
    robot, self-collision) in the Hessian of the Lagrangian; False leaves it out (see
    :class:`planner.config.NlpConfig`'s field of the same name)."""


@dataclass(frozen=True)
class Phase:
    """One phase of a skeleton: the motion that ends with action a_k (paper eq. (4)).

    Attributes:
        k: switch number (1-based) at its end.
        action: the action at its end.
        element: id of that action's element.
        q0, q1: agent → (n_dof,) switching configurations at its start and end (x^seq).
        moving: the agents that move (the others wait at ``q0``).
        holder: the agent that holds ``element`` during the phase, or None (it waits at
            the stock).
        grasp: (4, 4) T_tool_element of the holder's grasp, or None.
        T_static: (4, 4) the element's pose while nobody holds it (at the stock), or None.
        placed: elements at their targets during the phase (obstacles).
        contacts: (agent, element, end) for each tool that touches ``element`` at the phase's
            ``start`` or ``end`` (it takes it there, or has just let go of it).
    """

    k: int
    action: ActionName
    element: str
    q0: Mapping[str, Array]
    q1: Mapping[str, Array]
    moving: tuple[str, ...]
    holder: str | None
    grasp: Array | None
    T_static: Array | None
    placed: frozenset[str]
    contacts: tuple[tuple[str, str, Literal["start", "end"]], ...]

    @property
    def label(self) -> str:
        """``"handover e12"``."""
        return f"{self.action} {self.element}"

    def element_pose(self, q: Mapping[str, Array], fleet: Fleet) -> Array:
        """(4, 4) the element's world pose at configuration ``q``."""
        if self.holder is None:
            assert self.T_static is not None
            return self.T_static
        assert self.grasp is not None
        return fleet.robot(self.holder).tool_pose(q[self.holder]) @ self.grasp


def phases_of(problem: BoundProblem, seq: BoundResult) -> tuple[Phase, ...]:
    """The K phases of a subgoal from its P_seq solution (configurations, poses, grasps)."""
    if seq.configurations is None:
        raise ValueError("P_seq has no solution to take the switching configurations from")
    fleet = problem.fleet
    crane, mobile = fleet.crane.name, fleet.mobile.name
    roles = {"crane": crane, "mobile": mobile}
    Q = seq.configurations
    out = []
    elements = problem.skeleton.elements
    for k in range(1, problem.skeleton.n_switches + 1):
        j, action = (k - 1) // 4, ELEMENT_ACTIONS[(k - 1) % 4]
        eid = elements[j]
        q0 = {a: np.asarray(Q[a][k - 1], dtype=float) for a in (crane, mobile)}
        q1 = {a: np.asarray(Q[a][k], dtype=float) for a in (crane, mobile)}
        grasps = seq.grasps.get(eid, {})
        holder = {"pick": None, "liftUp": crane, "handover": crane, "place": mobile}[action]
        T_static = None
        if holder is None:
            # Waiting at the stock: where the crane's grasp at the pick says it is.
            T_static = fleet.crane.tool_pose(q1[crane]) @ grasps[crane]
        contacts: list[tuple[str, str, Literal["start", "end"]]] = []
        if action == "pick":
            contacts.append((crane, eid, "end"))
        elif action == "handover":
            contacts.append((mobile, eid, "end"))
        elif action == "place":
            contacts.append((crane, eid, "start"))
        placed = problem.placed | frozenset(elements[:j])
        out.append(
            Phase(
                k,
                action,
                eid,
                q0,
                q1,
                tuple(roles[r] for r in MOVING[action]),
                holder,
                None if holder is None else np.asarray(grasps[holder], dtype=float),
                T_static,
                placed,
                tuple(contacts),
            )
        )
    return tuple(out)


# ---- the exact check -------------------------------------------------------------------------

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


#: States of a motion the scene checks in one batch (:meth:`PathChecker.valid_motion`).
MOTION_CHUNK = 10


class PathChecker:
    """Exact validity of states and paths of a phase: the collision world (:mod:`planner.scene`)
    plus the element's mesh where the scene's hulls are too coarse.

    Held elements against placed ones are re-checked with both meshes (:class:`planner.verify.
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
                d = self.meshes.shape_element(geom, T, phase.element, phase.T_static, tol)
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
        return all(p in contacts and d <= depths[p] + CONTACT_SLACK for p, d in hits.items())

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
        the end state ``q``: as deep as there, and half of ``CONTACT_SLACK`` more."""
        d0 = self._tool_gap(phase, q, p)
        return max(0.0, -(d0 if d0 is not None else 0.0)) + CONTACT_SLACK / 2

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


# ---- the phase NLP ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PhaseShape:
    """What fixes a compiled phase NLP (one compilation serves every phase of that shape).

    Attributes:
        moving: the agents with joint variables.
        steps: waypoints n_t (the last is the phase's fixed end).
        n_vertices: vertices per element and obstacle (padded).
        robot_slots: agent → (capsule, obstacle) slots per step.
        element_slots: separating-plane slots per step.
        element_capsules: (capsule, element) slots per step.
        robot_pairs: (crane capsule, mobile capsule) slots per waypoint.
    """

    moving: tuple[str, ...]
    steps: int
    n_vertices: int
    robot_slots: tuple[tuple[str, int], ...]
    element_slots: int
    element_capsules: int
    robot_pairs: int


@dataclass(eq=False)
class PhaseNlp:
    """A compiled phase NLP and what maps its vectors to the world.

    Attributes:
        shape: its shape.
        komo: the compiled NLP.
        capsules: agent → capsules (the order of the geometry outputs).
        geometry: ``(x, p) -> (capsule ends per agent, element poses)`` at waypoints 0…n_t.
        self_pairs: agent → capsule index pairs that may not touch.
    """

    shape: PhaseShape
    komo: KomoNlp
    capsules: dict[str, list[CapsuleDef]]
    geometry: ca.Function
    self_pairs: dict[str, list[tuple[int, int]]]

    def evaluate(self, x: Array, p: Array) -> tuple[dict[str, Array], Array]:
        """Capsule ends agent → (n_t + 1, m, 2, 3) and element poses (n_t + 1, 4, 4)."""
        out = self.geometry(x, p)
        n1 = self.shape.steps + 1
        caps = {}
        for i, (name, cs) in enumerate(self.capsules.items()):
            caps[name] = np.asarray(out[i]).reshape(n1, len(cs), 2, 3)
        flat = np.asarray(out[len(self.capsules)]).reshape(n1, 12)
        poses = np.zeros((n1, 4, 4))
        poses[:, :3, :3] = flat[:, :9].reshape(n1, 3, 3).transpose(0, 2, 1)
        poses[:, :3, 3] = flat[:, 9:]
        poses[:, 3, 3] = 1.0
        return caps, poses


def _world_point(pose: ft.Pose, point: Array) -> Any:
    return pose[1] + pose[0] @ ca.DM(np.asarray(point).reshape(3, 1))


def _halfspaces(
    kb: KomoBuilder, name: str, points: Sequence[Any], count: int, *, curvature: bool = True
) -> None:
    """Rows ``w_j · p - c_j ≥ 0`` of ``count`` slots for every point p of ``points``.

    ``points`` are (3, count) matrices (column j: a point of slot j); ``{name}/w`` (3, count)
    and ``{name}/c`` (count, 1) are parameters: the unit normal of a plane that has the
    obstacle behind it and the offset the points keep in front of it. An empty slot has
    w = 0, c = -1.
    """
    w = kb.parameter(f"{name}/w", (3, count))
    c = kb.parameter(f"{name}/c", (count, 1))
    rows = [(ca.sum1(w * P)).T - c for P in points]
    kb.constrain(f"{name}/rows", ca.vertcat(*rows), curvature=curvature)


def self_pairs(robot: Robot, caps: Sequence[CapsuleDef]) -> list[tuple[int, int]]:
    """Capsule index pairs of one robot on different bodies whose shapes may not touch."""
    out = []
    for i, a in enumerate(caps):
        for j in range(i + 1, len(caps)):
            b = caps[j]
            if a.link == b.link or a.shape == b.shape:
                continue
            if frozenset((a.shape, b.shape)) in robot.allowed:
                continue
            out.append((i, j))
    return out


def build_phase_nlp(fleet: Fleet, shape: PhaseShape, opt: FullConfig) -> PhaseNlp:
    """Build the NLP of one phase shape with the KOMO builder (done once per shape)."""
    crane, mobile = fleet.crane, fleet.mobile
    robots = {crane.name: crane, mobile.name: mobile}
    n = shape.steps
    agents = [AgentVars(r.name, r.lower, r.upper, r.weights) for r in robots.values()]
    idle = {a: set(range(1, n + 1)) for a in robots if a not in shape.moving}
    kb = KomoBuilder(agents, 1, n, idle)
    caps = {a: robot_capsules(r) for a, r in robots.items()}
    fk = {a: SymbolicKinematics(r.model) for a, r in robots.items()}
    V = shape.n_vertices
    slots = dict(shape.robot_slots)
    SE, SC, SR = shape.element_slots, shape.element_capsules, shape.robot_pairs
    # The clearance rows are inequalities; without their curvature the Hessian is the
    # objective's and the frames' (planner.nlp.komo.KomoBuilder.constrain).
    curved = opt.collision_curvature
    ground = kb.parameter("ground_z", (1, 1))
    e_verts = kb.parameter("elem/verts", (3, V))
    G = (kb.parameter("elem/G_R", (3, 3)), kb.parameter("elem/G_p", (3, 1)))
    S = (kb.parameter("elem/S_R", (3, 3)), kb.parameter("elem/S_p", (3, 1)))
    # One flag per moving agent (it holds the element) and one for "nobody holds it".
    mode = kb.parameter("elem/mode", (len(shape.moving) + 1, 1))

    def frame(q: Mapping[str, Any]) -> tuple[dict[str, tuple[Any, Any]], ft.Pose]:
        """Capsule ends (A, B) (3, m) of each agent and the element's pose at joint values q."""
        out, tools = {}, {}
        for a in robots:
            b = fk[a].body_poses(q[a])
            A = ca.horzcat(*[_world_point(b[c.link], c.a) for c in caps[a]])
            B = ca.horzcat(*[_world_point(b[c.link], c.b) for c in caps[a]])
            out[a] = (A, B)
            tools[a] = fk[a].frame_pose(None, "tool", b)
        R, p = mode[-1] * S[0], mode[-1] * S[1]
        for i, a in enumerate(shape.moving):
            Ri, pi = ft.compose(tools[a], G)
            R, p = R + mode[i] * Ri, p + mode[i] * pi
        return out, (R, p)

    ends: dict[str, list[tuple[Any, Any]]] = {a: [] for a in robots}
    mid_ends: dict[str, list[tuple[Any, Any]]] = {a: [] for a in robots}
    poses: list[ft.Pose] = []
    mid_poses: list[ft.Pose] = []
    for t in range(n + 1):
        e, pose = frame({a: kb.q(a, t) for a in robots})
        for a in robots:
            ends[a].append(e[a])
        poses.append(pose)
        if t < n:
            # The state half-way through the step: the swept rows take it too, so a rotation
            # between two waypoints deviates from them by a quarter of its chord's sagitta.
            e, pose = frame({a: (kb.q(a, t) + kb.q(a, t + 1)) / 2 for a in robots})
            for a in robots:
                mid_ends[a].append(e[a])
            mid_poses.append(pose)
    held = sum(mode[i] for i in range(len(shape.moving)))
    names = list(robots)
    self_p = {a: self_pairs(robots[a], caps[a]) for a in robots}
    rpairs: dict[int, tuple[Any, Any, Any, Any]] = {}
    for s in range(n):
        t0, t1 = s, s + 1
        # (a) robot capsules vs obstacles: the axis ends at the step's waypoints and half-way
        # between stay in front of a plane that has the obstacle behind it (a half-space
        # linearisation of the signed distance, re-planned between solves)
        for a in shape.moving:
            sel = kb.parameter(f"pairs/{a}/{s}/sel", (len(caps[a]), slots[a]))
            pts = [M @ sel for t in (t0, t1) for M in ends[a][t]]
            pts += [M @ sel for M in mid_ends[a][s]]
            _halfspaces(kb, f"pairs/{a}/{s}", pts, slots[a], curvature=curved)
        # (b) the held element vs obstacles: its vertices at both waypoints and half-way
        X = ca.horzcat(
            ft.to_world(poses[t0], e_verts),
            ft.to_world(mid_poses[s], e_verts),
            ft.to_world(poses[t1], e_verts),
        )
        w_e = kb.parameter(f"eslots/{s}/w", (3, SE))
        c_e = kb.parameter(f"eslots/{s}/c", (SE, 1))
        rows = [(w_e[:, j].T @ X).T - c_e[j] for j in range(SE)]
        kb.constrain(f"eslots/{s}/rows", ca.vertcat(*rows), curvature=curved)
        # (c) robot capsules vs the element (held, or at the stock), in the element's frame,
        # so the rows hold for the relative motion of the step
        sel = kb.parameter(f"ecaps/{s}/sel", (sum(len(caps[a]) for a in names), SC))
        pts = []
        for E_t, i_t, pose_t in (
            (ends, t0, poses[t0]),
            (mid_ends, s, mid_poses[s]),
            (ends, t1, poses[t1]),
        ):
            for side in (0, 1):
                P = ca.horzcat(*[E_t[a][i_t][side] for a in names]) @ sel
                pts.append(ft.to_local(pose_t, P))
        _halfspaces(kb, f"ecaps/{s}", pts, SC, curvature=curved)
        # (e) crane vs mobile robot: sampled points of one capsule against the other's axis,
        # at the waypoint and half-way through the step (the pairs of the nearest waypoint)
        key_t = t1 if t1 < n else n - 1
        if key_t not in rpairs:
            mc, mm = len(caps[crane.name]), len(caps[mobile.name])
            rpairs[key_t] = (
                kb.parameter(f"rpairs/{key_t}/sel_crane", (mc, SR)),
                kb.parameter(f"rpairs/{key_t}/sel_mobile", (mm, SR)),
                kb.parameter(f"rpairs/{key_t}/need", (SR, 1)),
                kb.parameter(f"rpairs/{key_t}/flip", (SR, 1)),
            )
        sel_c, sel_m, need_r, flip = rpairs[key_t]
        rows = []
        for E in [mid_ends] + ([ends] if t1 < n else []):
            i_t = s if E is mid_ends else t1
            Ac, Bc = E[crane.name][i_t][0] @ sel_c, E[crane.name][i_t][1] @ sel_c
            Am, Bm = E[mobile.name][i_t][0] @ sel_m, E[mobile.name][i_t][1] @ sel_m
            for j in range(SR):
                a1, b1, a2, b2 = Ac[:, j], Bc[:, j], Am[:, j], Bm[:, j]
                for u in (0.0, 0.5, 1.0):
                    p1, p2 = a1 + u * (b1 - a1), a2 + u * (b2 - a2)
                    d1 = ft.point_segment_distance_sq(p1, a2, b2)
                    d2 = ft.point_segment_distance_sq(p2, a1, b1)
                    rows.append((1 - flip[j]) * d1 + flip[j] * d2 - need_r[j])
        kb.constrain(f"robots/{s}", ca.vertcat(*rows), curvature=curved)
        if t1 == n:
            continue  # the end is fixed: what follows constrains variable waypoints only
        # (d) the ground
        rows = []
        for a in shape.moving:
            A, B = ends[a][t1]
            for i, c in enumerate(caps[a]):
                if c.ground:
                    rows += [A[2, i] - c.radius - ground, B[2, i] - c.radius - ground]
        rows.append((held * (ft.to_world(poses[t1], e_verts)[2, :] - ground)).T)
        kb.constrain(f"ground/{t1}", ca.vertcat(*rows))
        # (f) self-collision of the moving agents
        for a in shape.moving:
            A, B = ends[a][t1]
            rows = []
            for i, j2 in self_p[a]:
                ci, cj = caps[a][i], caps[a][j2]
                need_s = (ci.radius + cj.radius + opt.margin) ** 2
                li, lj = float(np.linalg.norm(ci.b - ci.a)), float(np.linalg.norm(cj.b - cj.a))
                short, long_ = (i, j2) if li <= lj else (j2, i)
                for u in (0.0, 0.5, 1.0):
                    pt = A[:, short] + u * (B[:, short] - A[:, short])
                    rows.append(ft.point_segment_distance_sq(pt, A[:, long_], B[:, long_]) - need_s)
            if rows:
                kb.constrain(f"self/{a}/{t1}", ca.vertcat(*rows), curvature=curved)
    # f_path: squared accelerations, at rest at both ends (q_{-1} = q_0, q_{n+1} = q_n).
    kb.path_cost(1.0, order=2)
    for a in shape.moving:
        w = np.sqrt(robots[a].weights)
        kb.cost(w * (kb.q(a, n - 1) - kb.q(a, n)))
    komo = kb.build(
        f"full_{'_'.join(shape.moving)}_{n}",
        {
            "max_iter": opt.ipopt_max_iter,
            "tol": opt.ipopt_tol,
            "constr_viol_tol": opt.ipopt_tol,
            "acceptable_tol": 1e-4,
            "acceptable_constr_viol_tol": opt.ipopt_tol,
            "max_cpu_time": opt.ipopt_max_time,
            "max_wall_time": 4 * opt.ipopt_max_time,
            # A warm start: the guess (the line, a detour, an RRT path, the last iterate of a
            # refinement) is close to the path, with fixed ends, so the barrier starts small
            # and the point is not pushed off its bounds. On 31 phase NLPs of the pavilion's
            # first 14 parts, side by side: median CPU 0.22 s against 0.53 s from a cold
            # start with the adaptive barrier update (what this was), 20 iterations against
            # 40, the same 25 feasible.
            "warm_start_init_point": "yes",
            "warm_start_bound_push": 1e-6,
            "warm_start_mult_bound_push": 1e-6,
            "mu_strategy": "monotone",
            "mu_init": 1e-4,
            "print_level": 0,
            **dict(opt.ipopt_options),
        },
        None if opt.compile_dir is None or n != opt.steps else Path(opt.compile_dir),
    )
    outs = [ca.vertcat(*[ca.vec(ca.vertcat(A, B)).T for A, B in ends[a]]) for a in names]
    outs.append(ca.vertcat(*[ca.horzcat(ca.vec(R).T, p.T) for R, p in poses]))
    geometry = ca.Function("geometry", [kb.x_vector(), kb.p_vector()], outs)
    return PhaseNlp(shape, komo, caps, geometry, self_p)


# ---- host side: slots, guesses, solves -------------------------------------------------------


@dataclass(eq=False)
class PathCache:
    """What the path bounds of one design, fleet and scene reuse: compiled phase NLPs, meshes.

    A cache, not an input: two caches give the same answers (not thread-safe).
    """

    problem_workspace: Any
    meshes: ElementMeshes
    _nlps: dict[tuple[PhaseShape, FullConfig], PhaseNlp] = field(default_factory=dict)
    _checkers: dict[int, PathChecker] = field(default_factory=dict)
    _dist: _Distances | None = None
    _outlines: dict[tuple[str, float], Array | None] = field(default_factory=dict)

    def outline(self, design: Design, eid: str, below: float) -> Array | None:
        """The floor outline of an element's part below a height (computed once)."""
        key = (eid, round(below, 3))
        if key not in self._outlines:
            e = design.element(eid)
            self._outlines[key] = footprint(
                np.asarray(e.vertices_world), np.asarray(e.faces), below
            )
        return self._outlines[key]

    @classmethod
    def of(cls, problem: BoundProblem) -> PathCache:
        """The cache of the workspace of a problem (made on first use).

        Kept beside the colleague's :class:`planner.nlp.workspace.Workspace` (weakly, so it
        goes with it): the subgoals of one run share a workspace, and a phase NLP takes
        seconds to build. A cache changes no answer.
        """
        ws = problem.workspace
        cache = _CACHES.get(ws)
        if cache is None:
            cache = _CACHES[ws] = cls(ws, ws.meshes)
        return cache

    def nlp(self, fleet: Fleet, shape: PhaseShape, opt: FullConfig) -> PhaseNlp:
        """The compiled NLP of a phase shape (built on first use)."""
        key = (shape, opt)
        if key not in self._nlps:
            t0 = time.perf_counter()
            self._nlps[key] = build_phase_nlp(fleet, shape, opt)
            log.info("built P_full phase NLP %s in %.2f s", shape.moving, time.perf_counter() - t0)
        return self._nlps[key]

    def distances(self, problem: BoundProblem) -> _Distances:
        """The coal distances of a problem's world (one per problem)."""
        if self._dist is None or self._dist.scene is not problem.scene:
            self._dist = _Distances(problem)
        return self._dist

    def checker(self, problem: BoundProblem) -> PathChecker:
        """The exact checker of a problem (one per problem)."""
        key = id(problem)
        if key not in self._checkers:
            self._checkers.clear()
            self._checkers[key] = PathChecker(problem, self.meshes, self.distances(problem))
        return self._checkers[key]


#: Path caches by workspace: a cache, not state (see :meth:`PathCache.of`).
_CACHES: weakref.WeakKeyDictionary[Any, PathCache] = weakref.WeakKeyDictionary()


def rest_profile(n: int) -> Array:
    """(n + 1,) s_0 = 0 … s_n = 1 minimising the squared second differences of s with
    s_{-1} = s_0 and s_{n+1} = s_n: the rest-to-rest time law of a straight-line motion."""
    if n == 1:
        return np.array([0.0, 1.0])
    # Unknowns s_1 … s_{n-1}; residuals: accelerations at waypoints 0 … n.
    m = n - 1
    rows, rhs = [], []

    def unit(i: int) -> Array:
        """s_i as an affine function of the unknowns (the last entry: the constant)."""
        e = np.zeros(m + 1)
        if i <= 0:
            return e  # s = 0
        if i >= n:
            e[-1] = 1.0
            return e
        e[i - 1] = 1.0
        return e

    for t in range(0, n + 1):
        a = unit(min(t + 1, n)) - 2 * unit(t) + unit(max(t - 1, 0))
        rows.append(a[:-1])
        rhs.append(-a[-1])
    s, *_ = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)
    return np.concatenate([[0.0], s, [1.0]])


def straight_path(phase: Phase, n: int) -> dict[str, Array]:
    """agent → (n + 1, n_dof): the straight line from q0 to q1 with the rest-to-rest law."""
    s = rest_profile(n)[:, None]
    return {a: phase.q0[a] + s * (phase.q1[a] - phase.q0[a]) for a in phase.q0}


def resample(path: Mapping[str, Array], n: int, scale: Mapping[str, Array]) -> dict[str, Array]:
    """agent → (n + 1, n_dof): a piecewise-linear path resampled at equal scaled arc length
    (``scale``: agent → (n_dof,) metres per unit of each joint)."""
    names = list(path)
    X = np.concatenate([path[a] * scale[a] for a in names], axis=1)
    seg = np.linalg.norm(np.diff(X, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return {a: np.repeat(path[a][:1], n + 1, axis=0) for a in names}
    u = rest_profile(n) * s[-1]
    return {
        a: np.stack([np.interp(u, s, path[a][:, j]) for j in range(path[a].shape[1])], 1)
        for a in names
    }


@dataclass(frozen=True)
class PhasePath:
    """The path of one phase.

    Attributes:
        phase: the phase.
        q: agent → (n + 1, n_dof) waypoints from q0 to q1 (uniform in time).
        status: feasible, infeasible or timeout.
        reason: why not, in words ('' when feasible).
        method: ``line`` (the straight line passed), ``detour`` (the crane's lift-over path
            passed, :mod:`planner.bounds.detour`), ``nlp``, ``rrt`` or ``''`` (none).
        solves: IPOPT solves.
        iterations: IPOPT iterations.
        states: states the exact check tested.
        wall_time: seconds.
        hits: collisions of the last rejected path (empty when feasible).
    """

    phase: Phase
    q: Mapping[str, Array] | None
    status: BoundStatus
    reason: str = ""
    method: str = ""
    solves: int = 0
    iterations: int = 0
    states: int = 0
    wall_time: float = 0.0
    hits: tuple[PathHit, ...] = ()

    @property
    def feasible(self) -> bool:
        """A path was found."""
        return self.status is BoundStatus.FEASIBLE


#: A slot candidate: (score (its distance; -inf when forced), capsule index, unit normal
#: (3,) pointing from the obstacle to the capsule, offset the points keep along it).
_Candidate = tuple[float, int, Array, float]


class _PhaseSolver:
    """Fills the slots of one phase NLP and solves it, refining with the exact check."""

    def __init__(
        self,
        problem: BoundProblem,
        cache: PathCache,
        phase: Phase,
        steps: int,
        config: PlannerConfig,
        opt: FullConfig,
    ) -> None:
        self.problem, self.phase, self.opt = problem, phase, opt
        fleet = problem.fleet
        self.fleet = fleet
        ws = problem.workspace
        hulls = problem.scene.hulls.values()
        V = min(config.nlp.max_vertices, max(len(h.vertices) for h in hulls))
        caps = {r.name: robot_capsules(r) for r in (fleet.crane, fleet.mobile)}
        slots = tuple((a, min(opt.robot_slots, 3 * len(caps[a]))) for a in phase.moving)
        self.shape = PhaseShape(
            phase.moving,
            steps,
            V,
            slots,
            opt.element_slots,
            opt.element_capsules,
            opt.robot_pairs,
        )
        self.nlp = cache.nlp(fleet, self.shape, opt)
        self.checker = cache.checker(problem)
        hull = problem.scene.hulls[phase.element]
        self.e_verts = hull.vertices
        self.distances = cache.distances(problem)
        G = np.eye(4) if phase.grasp is None else phase.grasp
        Sx = np.eye(4) if phase.T_static is None else phase.T_static
        mode = np.zeros((len(phase.moving) + 1, 1))
        if phase.holder is None:
            mode[-1] = 1.0
        else:
            mode[phase.moving.index(phase.holder)] = 1.0
        base: dict[str, Array] = {
            "ground_z": np.array([[problem.scene.ground_z]]),
            "elem/verts": pad_vertices(hull.vertices, V),
            "elem/G_R": G[:3, :3],
            "elem/G_p": G[:3, 3].reshape(3, 1),
            "elem/S_R": Sx[:3, :3],
            "elem/S_p": Sx[:3, 3].reshape(3, 1),
            "elem/mode": mode,
        }
        for a in (fleet.crane.name, fleet.mobile.name):
            base[f"q0/{a}"] = np.asarray(phase.q0[a], dtype=float).reshape(-1, 1)
        self.base = base
        self.p_layout = self.nlp.komo.p
        self.p0 = self.p_layout.pack(base)
        ids = sorted(phase.placed)
        self.pool: list[Polytope] = [ws.polytope(i) for i in ids] + ws.keep_outs()
        self.pool_boxes = (
            np.stack([ob.box for ob in self.pool]) if self.pool else np.zeros((0, 2, 3))
        )

    # -- packing --------------------------------------------------------------------------

    def pack(self, Q: Mapping[str, Array]) -> Array:
        """The variable vector of a path guess (agent → (n + 1, n_dof))."""
        xv = {}
        for a in self.phase.moving:
            for t in range(1, self.shape.steps + 1):
                xv[f"q/{a}/{t}"] = Q[a][t].reshape(-1, 1)
        return self.nlp.komo.x.pack(xv)

    def unpack(self, x: Array) -> dict[str, Array]:
        """agent → (n + 1, n_dof) waypoints of a variable vector."""
        blocks = self.nlp.komo.x.index()
        out = {}
        for a in self.phase.q0:
            rows = [np.asarray(self.phase.q0[a], dtype=float)]
            for t in range(1, self.shape.steps + 1):
                b = blocks.get(f"q/{a}/{t}")
                rows.append(rows[-1] if b is None else b.take(x).ravel())
            out[a] = np.vstack(rows)
        return out

    # -- slots ----------------------------------------------------------------------------

    def _near_end(self, s: int) -> list[int]:
        """Fixed waypoints (0 and/or n) within ``contact_steps`` of step s."""
        n, c = self.shape.steps, self.opt.contact_steps
        out = []
        if s < c:
            out.append(0)
        if s >= n - c:
            out.append(n)
        return out

    def slots(
        self, x: Array, forced: Mapping[tuple[int, str], set[tuple[str, str]]]
    ) -> tuple[Array, Array]:
        """Parameters of every slot from the geometry at ``x`` (the nearest pairs and their
        planes), and the mask of variables held fixed (the phase's end)."""
        shape, phase = self.shape, self.phase
        caps_geo, poses = self.nlp.evaluate(x, self.p0)
        values = dict(self.base)
        xb = self.nlp.komo.x.index()
        fixed = np.zeros(self.nlp.komo.x.size, dtype=bool)
        for a in phase.moving:
            b = xb[f"q/{a}/{shape.steps}"]
            fixed[b.start : b.start + b.size] = True
        n = shape.steps
        names = list(self.nlp.capsules)
        for s in range(n):
            ends_fixed = self._near_end(s)
            for a, S_a in shape.robot_slots:
                cands = self._robot_candidates(
                    s, a, caps_geo[a], ends_fixed, forced.get((s, a), set())
                )
                self._fill(f"pairs/{a}/{s}", cands, S_a, len(self.nlp.capsules[a]), values)
            self._element_slots(s, poses, ends_fixed, forced.get((s, "element"), set()), values)
            cands = self._capsule_candidates(
                s, caps_geo, poses, names, ends_fixed, forced.get((s, "ecaps"), set())
            )
            n_caps = sum(len(self.nlp.capsules[a]) for a in names)
            self._fill(f"ecaps/{s}", cands, shape.element_capsules, n_caps, values)
            if s + 1 < n:
                self._robot_pairs(s + 1, caps_geo, forced.get((s + 1, "robots"), set()), values)
        return self.p_layout.pack(values), fixed

    def _plane_of(self, s: int, found: Sequence[tuple[float, Array]]) -> tuple[float, Array]:
        """The distance of a pair over step s and the normal of its plane: from a fixed end of
        the step if it has one — its points cannot move, so the plane must suit them, and a
        guess that runs through the obstacle has a meaningless penetration normal — else from
        the nearer waypoint."""
        d = min(f[0] for f in found)
        fixed = self._fixed_in(s)
        if fixed:
            return d, found[fixed[0] - s][1]
        return d, min(found, key=lambda f: f[0])[1]

    def _fixed_in(self, s: int) -> list[int]:
        """The fixed waypoints (0, n_t) among step s's two."""
        return [t for t in (s, s + 1) if t in (0, self.shape.steps)]

    def _gap(self, d_end: float, fixed: Sequence[Array], normal: Array, base: float) -> float:
        """The clearance a slot keeps in front of its plane.

        The margin; next to a fixed end where the pair is closer than the margin (a touch,
        neighbours at the target), what it has there less a hair (the ends are fixed: the
        path only may not go deeper than they are); and never more than the fixed points of
        the step have in front of this plane (rows of constants must hold).
        """
        m = self.opt.margin
        gap = m if d_end >= m else d_end - 2e-4
        for P in fixed:
            gap = min(gap, float(np.min(np.atleast_2d(P) @ normal)) - base - 1e-4)
        return gap

    def _near(self, lo: Array, hi: Array) -> NDArray[np.int64]:
        """Indices of pool obstacles whose box meets [lo, hi]."""
        if not self.pool:
            return np.zeros(0, dtype=np.int64)
        B = self.pool_boxes
        return np.flatnonzero(np.all(B[:, 0] <= hi, axis=1) & np.all(B[:, 1] >= lo, axis=1))

    def _robot_candidates(
        self,
        s: int,
        agent: str,
        geo: Array,
        ends_fixed: Sequence[int],
        forced: set[tuple[str, str]],
    ) -> list[_Candidate]:
        """(a): (capsule, obstacle) pairs of an agent near step s, with their planes."""
        opt, dist = self.opt, self.distances
        caps = self.nlp.capsules[agent]
        out: list[_Candidate] = []
        for ci, c in enumerate(caps):
            E = geo[[s, s + 1], ci].reshape(-1, 3)
            lo = E.min(axis=0) - c.radius - opt.prefilter
            hi = E.max(axis=0) + c.radius + opt.prefilter
            for oi in self._near(lo, hi):
                ob = self.pool[oi]
                key = (c.shape, ob.name)
                found = [dist.capsule_obstacle(geo[t, ci], c.radius, ob.name) for t in (s, s + 1)]
                d, normal = self._plane_of(s, found)
                if key not in forced and d > opt.prefilter:
                    continue
                d_end = min(
                    (dist.capsule_obstacle(geo[e, ci], c.radius, ob.name)[0] for e in ends_fixed),
                    default=math.inf,
                )
                base = float(np.max(ob.vertices @ normal)) + c.radius
                fixed_pts = [geo[t, ci] for t in self._fixed_in(s)]
                offset = base + self._gap(d_end, fixed_pts, normal, base)
                out.append((-math.inf if key in forced else d, ci, normal, offset))
        return out

    def _capsule_candidates(
        self,
        s: int,
        caps_geo: Mapping[str, Array],
        poses: Array,
        names: Sequence[str],
        ends_fixed: Sequence[int],
        forced: set[tuple[str, str]],
    ) -> list[_Candidate]:
        """(c): capsules near the element over step s, with planes in the element's frame."""
        opt, phase, dist = self.opt, self.phase, self.distances
        flat = [(a, i, c) for a in names for i, c in enumerate(self.nlp.capsules[a])]
        Y = self.e_verts
        lo_e, hi_e = Y.min(axis=0), Y.max(axis=0)
        out: list[_Candidate] = []
        for kk, (a, i, c) in enumerate(flat):
            if c.tool and a == phase.holder:
                continue  # the holder's tool touches what it holds (Table I stable)
            local = {}
            for t in {s, s + 1, *ends_fixed}:
                T = poses[t]
                local[t] = (caps_geo[a][t, i] - T[:3, 3]) @ T[:3, :3]
            E = np.concatenate([local[s], local[s + 1]])
            if np.any(E.min(axis=0) - c.radius - opt.prefilter > hi_e) or np.any(
                E.max(axis=0) + c.radius + opt.prefilter < lo_e
            ):
                continue
            key = (c.shape, "")
            found = [dist.capsule_element(local[t], c.radius, phase.element) for t in (s, s + 1)]
            d, normal = self._plane_of(s, found)
            if key not in forced and d > opt.prefilter:
                continue
            d_end = min(
                (dist.capsule_element(local[e], c.radius, phase.element)[0] for e in ends_fixed),
                default=math.inf,
            )
            base = float(np.max(Y @ normal)) + c.radius
            fixed_pts = [local[t] for t in self._fixed_in(s)]
            offset = base + self._gap(d_end, fixed_pts, normal, base)
            out.append((-math.inf if key in forced else d, kk, normal, offset))
        return out

    def _fill(
        self,
        name: str,
        cands: list[_Candidate],
        count: int,
        n_caps: int,
        values: dict[str, Array],
    ) -> None:
        """Write the ``count`` nearest candidates into the slots ``name``."""
        chosen = sorted(cands, key=lambda c: (c[0], c[1]))[:count]
        sel = np.zeros((n_caps, count))
        w = np.zeros((3, count))
        c = np.full((count, 1), -1.0)
        for j, (_, ci, normal, offset) in enumerate(chosen):
            sel[ci, j] = 1.0
            w[:, j] = normal
            c[j, 0] = offset
        values[f"{name}/sel"] = sel
        values[f"{name}/w"] = w
        values[f"{name}/c"] = c

    def _element_slots(
        self,
        s: int,
        poses: Array,
        ends_fixed: Sequence[int],
        forced: set[tuple[str, str]],
        values: dict[str, Array],
    ) -> None:
        """(b): obstacles near the held element over step s, with their planes."""
        opt, dist = self.opt, self.distances
        SE = self.shape.element_slots
        w = np.zeros((3, SE))
        c = np.full((SE, 1), -1.0)
        if self.phase.holder is not None and self.pool:
            W = [self.e_verts @ poses[t][:3, :3].T + poses[t][:3, 3] for t in (s, s + 1)]
            Vall = np.concatenate(W)
            near = self._near(Vall.min(axis=0) - opt.prefilter, Vall.max(axis=0) + opt.prefilter)
            scored = []
            eid = self.phase.element
            for oi in near:
                ob = self.pool[oi]
                found = [dist.element_obstacle(eid, poses[t], ob.name) for t in (s, s + 1)]
                d, normal = self._plane_of(s, found)
                key = ("", ob.name)
                if key not in forced and d > opt.prefilter:
                    continue
                d_end = min(
                    (dist.element_obstacle(eid, poses[e], ob.name)[0] for e in ends_fixed),
                    default=math.inf,
                )
                base = float(np.max(ob.vertices @ normal))
                fixed_pts = [W[t - s] for t in self._fixed_in(s)]
                offset = base + self._gap(d_end, fixed_pts, normal, base)
                scored.append((-math.inf if key in forced else d, ob.name, normal, offset))
            scored.sort(key=lambda r: (r[0], r[1]))
            for j, (_, _, normal, offset) in enumerate(scored[:SE]):
                w[:, j] = normal
                c[j, 0] = offset
        values[f"eslots/{s}/w"] = w
        values[f"eslots/{s}/c"] = c

    def _robot_pairs(
        self,
        t: int,
        caps_geo: Mapping[str, Array],
        forced: set[tuple[str, str]],
        values: dict[str, Array],
    ) -> None:
        opt = self.opt
        crane, mobile = self.fleet.crane.name, self.fleet.mobile.name
        cc, cm = self.nlp.capsules[crane], self.nlp.capsules[mobile]
        SR = self.shape.robot_pairs
        u = np.linspace(0, 1, 7)[:, None]
        scored = []
        for i, a in enumerate(cc):
            ea = caps_geo[crane][t, i]
            pa = ea[0] + u * (ea[1] - ea[0])
            for j, b in enumerate(cm):
                eb = caps_geo[mobile][t, j]
                pb = eb[0] + u * (eb[1] - eb[0])
                gap = (
                    float(np.min(np.linalg.norm(pa[:, None] - pb[None], axis=2)))
                    - a.radius
                    - b.radius
                )
                if (a.shape, b.shape) in forced:
                    scored.append((-math.inf, i, j))
                elif gap <= opt.prefilter:
                    scored.append((gap, i, j))
        scored.sort()
        sel_c = np.zeros((len(cc), SR))
        sel_m = np.zeros((len(cm), SR))
        need = np.full((SR, 1), -1.0)
        flip = np.zeros((SR, 1))
        for k_, (_, i, j) in enumerate(scored[:SR]):
            sel_c[i, k_] = sel_m[j, k_] = 1.0
            need[k_, 0] = (cc[i].radius + cm[j].radius + opt.margin) ** 2
            flip[k_, 0] = float(
                np.linalg.norm(cc[i].b - cc[i].a) > np.linalg.norm(cm[j].b - cm[j].a)
            )
        values[f"rpairs/{t}/sel_crane"] = sel_c
        values[f"rpairs/{t}/sel_mobile"] = sel_m
        values[f"rpairs/{t}/need"] = need
        values[f"rpairs/{t}/flip"] = flip

    # -- forcing pairs the exact check found ----------------------------------------------

    def force(
        self,
        hits: Sequence[PathHit],
        t_end: float,
        forced: dict[tuple[int, str], set[tuple[str, str]]],
    ) -> bool:
        """Add the pairs of ``hits`` to the slots of the steps around them; True if any is new."""
        n = self.shape.steps
        new = False
        for h in hits:
            s0 = min(n - 1, int(h.time / max(t_end, 1e-12) * n))
            for a, b in h.pairs:
                key: tuple[str, tuple[str, str]] | None = None
                if b.startswith(("element:", "keep-out:")) and "/" in a:
                    agent, shape = a.split("/", 1)
                    if agent in self.phase.moving:
                        key = (agent, (shape, b))
                elif a.startswith("held:") and b.startswith(("element:", "keep-out:")):
                    key = ("element", ("", b))
                elif b.startswith(("held:", "stock:")) and "/" in a:
                    key = ("ecaps", (a.split("/", 1)[1], ""))
                elif "/" in a and "/" in b and a.split("/")[0] != b.split("/")[0]:
                    ca_, cb_ = (a, b) if a.startswith(self.fleet.crane.name) else (b, a)
                    key = ("robots", (ca_.split("/", 1)[1], cb_.split("/", 1)[1]))
                if key is None:
                    continue
                for s in range(max(0, s0 - 1), min(n, s0 + 2)):
                    group = key[0]
                    index = s if group != "robots" else max(1, min(n - 1, s))
                    bucket = forced.setdefault((index, group), set())
                    if key[1] not in bucket:
                        bucket.add(key[1])
                        new = True
        return new


#: An iterate whose rows are violated by at most this much (m, or m² for the robot pairs) is
#: judged by the exact check like a converged one: the rows are conservative stand-ins for
#: the geometry, and IPOPT often stops at its time limit a fraction of a millimetre short
#: when an element settles between its neighbours.
NEAR_FEASIBLE = 1e-3

#: A refinement that leaves the exact check finding only pairs it found before, each at least
#: this share of its depth then, stops the phase: the NLP carried them and could not clear
#: them (its rows sample the geometry), so more solves only cost time before P_RRT.
STAGNATION = 0.5


def solve_phase(
    problem: BoundProblem,
    cache: PathCache,
    phase: Phase,
    config: PlannerConfig,
    opt: FullConfig,
    stop: Callable[[], bool],
    init: Mapping[str, Array] | None = None,
    steps: int | None = None,
) -> PhasePath:
    """P_full of one phase: the straight line if it is valid, else the NLP with refinements.

    ``init`` (agent → (m, n_dof), e.g. an RRT path) is resampled to the NLP's waypoints and
    used as the initial guess instead of the straight line (§IV-F smoothing).
    """
    t0 = time.perf_counter()
    n = steps or opt.steps
    checker = cache.checker(problem)
    problem.scene.sync(phase.placed)
    states = 0
    t_grid = np.linspace(0.0, 1.0, n + 1)
    if init is None:
        Q = straight_path(phase, n)
        hits, states = checker.check(phase, t_grid, Q, opt.check_step, first=True)
        if not hits:
            return PhasePath(
                phase,
                Q,
                BoundStatus.FEASIBLE,
                method="line",
                states=states,
                wall_time=time.perf_counter() - t0,
            )
        lifted = _detour(problem, checker, phase, n)
        if lifted is not None:
            hits, n_states = checker.check(phase, t_grid, lifted, opt.check_step, first=True)
            states += n_states
            if not hits:
                return PhasePath(
                    phase,
                    lifted,
                    BoundStatus.FEASIBLE,
                    method="detour",
                    states=states,
                    wall_time=time.perf_counter() - t0,
                )
            Q = lifted  # a better start for the NLP than the line through the structure
    else:
        Q = resample(init, n, joint_scale(problem.fleet))
    solver = _PhaseSolver(problem, cache, phase, n, config, opt)
    x = solver.pack(Q)
    forced: dict[tuple[int, str], set[tuple[str, str]]] = {}
    solves = iterations = 0
    last_hits: list[PathHit] = []
    previous: dict[tuple[str, str], float] = {}
    for _ in range(opt.max_refinements + 1):
        if stop():
            return PhasePath(
                phase,
                None,
                BoundStatus.TIMEOUT,
                f"{phase.label}: stopped",
                "nlp",
                solves,
                iterations,
                states,
                time.perf_counter() - t0,
            )
        # The planes of the rows come from the nearest points of the current iterate: each
        # solve moves the path, the next re-plans them there (a sequence of convex-ish NLPs).
        p, fixed = solver.slots(x, forced)
        sol = solver.nlp.komo.solve(x, p, stop, fixed)
        solves += 1
        iterations += sol.iterations
        if sol.violation > max(10 * opt.ipopt_tol, NEAR_FEASIBLE):
            return PhasePath(
                phase,
                solver.unpack(sol.x),
                BoundStatus.INFEASIBLE,
                f"{phase.label}: the NLP found no feasible path (IPOPT {sol.status}; rows "
                f"{sol.worst} violated by {sol.violation:.3g})",
                "nlp",
                solves,
                iterations,
                states,
                time.perf_counter() - t0,
            )
        x = sol.x
        Q = solver.unpack(x)
        last_hits, n_states = checker.check(phase, t_grid, Q, opt.check_step)
        states += n_states
        if not last_hits:
            return PhasePath(
                phase,
                Q,
                BoundStatus.FEASIBLE,
                "",
                "nlp",
                solves,
                iterations,
                states,
                time.perf_counter() - t0,
            )
        depth: dict[tuple[str, str], float] = {}
        for h in last_hits:  # each pair's deepest point along the path
            for pair, d in h.pairs.items():
                depth[pair] = max(depth.get(pair, 0.0), d)
        if (
            previous
            and depth.keys() <= previous.keys()
            and all(d > STAGNATION * previous[pair] for pair, d in depth.items())
        ):
            break  # forcing those pairs did not move the path off them: a re-solve won't
        previous = depth
        solver.force(last_hits, 1.0, forced)
    worst = max(last_hits, key=lambda h: max(h.pairs.values(), default=0.0))
    words = "; ".join(f"{a} hits {b} ({d * 1e3:.1f} mm)" for (a, b), d in worst.pairs.items())
    return PhasePath(
        phase,
        Q,
        BoundStatus.INFEASIBLE,
        f"{phase.label}: the exact check rejects the path at {worst.time:.2f} of the phase: "
        f"{words}",
        "nlp",
        solves,
        iterations,
        states,
        time.perf_counter() - t0,
        tuple(last_hits),
    )


def _detour(
    problem: BoundProblem, checker: PathChecker, phase: Phase, n: int
) -> dict[str, Array] | None:
    """The crane's lift-over path of a phase (:mod:`planner.bounds.detour`) at n + 1
    waypoints, or None when the straight line needs none."""
    held = {}
    if phase.holder is not None:
        T = phase.element_pose(phase.q0, problem.fleet)
        held[phase.holder] = checker.meshes.corners(phase.element) @ T[:3, :3].T + T[:3, 3]
    boxes = np.array([problem.scene.element_box(e) for e in sorted(phase.placed)]).reshape(-1, 2, 3)
    placed = sorted(phase.placed)
    cache = PathCache.of(problem)

    def outlines(below: float) -> list[Array]:
        found = (cache.outline(problem.design, e, below) for e in placed)
        return [P for P in found if P is not None]

    V = detour_vertices(problem.fleet, phase.q0, phase.q1, phase.moving, held, boxes, outlines)
    return None if V is None else resample_legs(V, n, joint_scale(problem.fleet))


def resample_legs(
    path: Mapping[str, Array], n: int, scale: Mapping[str, Array]
) -> dict[str, Array]:
    """agent → (n + 1, n_dof): a polyline through its vertices, each leg rest to rest.

    The n steps are shared among the legs in proportion to their scaled length (at least one
    each); every vertex is a waypoint, so the straight segments between waypoints the NLP and
    the exact check see are the polyline's own and cut no corner (a crane stops where it
    turns from hoisting to travelling).
    """
    names = list(path)
    X = np.concatenate([path[a] * scale[a] for a in names], axis=1)
    legs = np.linalg.norm(np.diff(X, axis=0), axis=1)
    keep = [i for i, d in enumerate(legs) if d > 1e-9]
    if not keep or n < len(keep):
        return resample(path, n, scale)
    share = legs[keep] / legs[keep].sum() * n
    counts = np.maximum(1, np.floor(share).astype(int))
    while counts.sum() < n:  # hand out the rest by the largest remainder
        counts[int(np.argmax(share - counts))] += 1
    while counts.sum() > n:
        counts[int(np.argmax(np.where(counts > 1, counts - share, -np.inf)))] -= 1
    out = {a: [path[a][:1]] for a in names}
    for i, c in zip(keep, counts, strict=True):
        s = rest_profile(int(c))[1:, None]
        for a in names:
            out[a].append(path[a][i] + s * (path[a][i + 1] - path[a][i]))
    return {a: np.concatenate(v) for a, v in out.items()}


def joint_scale(fleet: Fleet) -> dict[str, Array]:
    """agent → (n_dof,) metres per unit of each joint: 1 for a prismatic joint; for a revolute
    one how far, at home, the farthest point it turns is from its axis (shape corners and the
    tool, plus a metre for what the tool may hold), at least 1. A sampler's metric in these
    units measures motion in metres for every joint alike."""
    out = {}
    for r in fleet.robots:
        s = np.ones(r.n_dof)
        bodies = r.kinematics.body_poses(r.home)
        pts = [(bodies[sh.link], shape_box_corners(sh), sh.link) for sh in r.shapes]
        T_tool = r.tool_pose(r.home)
        for j, kind in enumerate(r.joint_kinds):
            if kind != "revolute":
                continue
            T_j = bodies[j + 1]
            axis, origin = T_j[:3, :3] @ r.axes[j], T_j[:3, 3]
            reach = 0.0
            for T, corners, link in pts:
                if link <= j:
                    continue
                P = corners @ T[:3, :3].T + T[:3, 3] - origin
                radial = P - np.outer(P @ axis, axis)
                reach = max(reach, float(np.max(np.linalg.norm(radial, axis=1))))
            if r.tool_link > j:
                d = T_tool[:3, 3] - origin
                reach = max(reach, float(np.linalg.norm(d - (d @ axis) * axis)) + 1.0)
            s[j] = max(1.0, reach)
        out[r.name] = s
    return out


@dataclass(frozen=True)
class PathProblem:
    """The input of the path bounds: a subgoal and its P_seq solution.

    Attributes:
        bound: the subgoal (design, placed, skeleton, fleet, scene, start).
        seq: a feasible P_seq solution (the switching configurations x^seq and grasps).
        cache: compiled phase NLPs and meshes shared by the subgoals of a run.
    """

    bound: BoundProblem
    seq: BoundResult
    cache: PathCache = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.cache is None:
            object.__setattr__(self, "cache", PathCache.of(self.bound))

    @property
    def phases(self) -> tuple[Phase, ...]:
        """The K phases."""
        return phases_of(self.bound, self.seq)


@dataclass(frozen=True)
class FullSolution:
    """P_full of a subgoal, phase by phase.

    Attributes:
        paths: one per phase solved (in phase order).
        wall_time: seconds.
        cpu_time: CPU seconds of this process.
    """

    paths: tuple[PhasePath, ...]
    wall_time: float
    cpu_time: float

    @property
    def feasible(self) -> bool:
        """Every phase has a path."""
        return all(p.feasible for p in self.paths)


def solve_full(
    problem: PathProblem,
    config: PlannerConfig,
    deadline: Deadline,
    opt: FullConfig | None = None,
    *,
    only: Sequence[int] | None = None,
    init: Mapping[int, Mapping[str, Array]] | None = None,
    steps: int | None = None,
) -> FullSolution:
    """P_full phase by phase: ``only`` the given phase numbers k (default all); ``init`` maps
    k to an initial path (agent → (m, n_dof)) to start from instead of the straight line."""
    opt = opt or FullConfig()
    t0, c0 = time.perf_counter(), time.process_time()
    budget = time.monotonic() + opt.t_max

    def stop() -> bool:
        return deadline.expired() or time.monotonic() >= budget

    out = []
    for phase in problem.phases:
        if only is not None and phase.k not in only:
            continue
        start = None if init is None else init.get(phase.k)
        if stop():
            status = BoundStatus.TIMEOUT if deadline.expired() else BoundStatus.INFEASIBLE
            out.append(PhasePath(phase, None, status, f"{phase.label}: no time left (t_max)"))
            continue
        path = solve_phase(problem.bound, problem.cache, phase, config, opt, stop, start, steps)
        if path.status is BoundStatus.TIMEOUT and not deadline.expired():
            path = PhasePath(
                phase,
                path.q,
                BoundStatus.INFEASIBLE,
                f"{phase.label}: t_max = {opt.t_max:g} s ran out",
                path.method,
                path.solves,
                path.iterations,
                path.states,
                path.wall_time,
            )
        log.debug(
            "P_full %s: %s %s %.0f ms",
            phase.label,
            path.status.value,
            path.method,
            path.wall_time * 1e3,
        )
        out.append(path)
    return FullSolution(tuple(out), time.perf_counter() - t0, time.process_time() - c0)


def full_bound(
    problem: PathProblem,
    config: PlannerConfig,
    deadline: Deadline,
    opt: FullConfig | None = None,
) -> BoundResult:
    """P_full of a subgoal from its P_seq solution; never raises for planning failures.

    ``configurations`` holds the whole path: agent → (K n_t + 1, n_dof), the start and n_t
    waypoints per phase; ``waypoints`` labels them.
    """
    if deadline.expired():
        return BoundResult(
            "full", BoundStatus.TIMEOUT, "P_full: the deadline passed before it started"
        )
    return to_bound_result("full", problem, solve_full(problem, config, deadline, opt))


def to_bound_result(bound: str, problem: PathProblem, sol: FullSolution) -> BoundResult:
    """A phase-by-phase solution as a :class:`BoundResult` (the path concatenated)."""
    iterations = sum(p.iterations for p in sol.paths)
    solves = sum(p.solves for p in sol.paths)
    if not sol.feasible:
        bad = next(p for p in sol.paths if not p.feasible)
        hit = bad.hits[0] if bad.hits else None
        collisions = tuple(
            Collision(a, b, -d, np.zeros(3), np.zeros(3))
            for (a, b), d in (hit.pairs.items() if hit else ())
            if a != "limits"
        )
        return BoundResult(
            bound,
            bad.status,
            f"P_{bound}: {bad.reason}",
            iterations=iterations,
            attempts=solves,
            wall_time=sol.wall_time,
            cpu_time=sol.cpu_time,
            failure=BoundFailure(
                element=bad.phase.element,
                action=bad.phase.action,
                waypoint=bad.phase.k,
                configuration=dict(bad.phase.q1),
                collisions=collisions,
            ),
        )
    names = list(sol.paths[0].phase.q0)
    first = sol.paths[0].q
    assert first is not None
    rows: dict[str, list[Array]] = {a: [first[a][:1]] for a in names}
    labels = ["start"]
    for p in sol.paths:
        assert p.q is not None
        n = len(p.q[names[0]]) - 1
        for a in names:
            rows[a].append(p.q[a][1:])
        labels += [f"{p.phase.label} {i}/{n}" for i in range(1, n + 1)]
    return BoundResult(
        bound,
        BoundStatus.FEASIBLE,
        "",
        configurations={a: np.concatenate(v) for a, v in rows.items()},
        waypoints=tuple(labels),
        grasps=problem.seq.grasps,
        attempts=solves,
        iterations=iterations,
        wall_time=sol.wall_time,
        cpu_time=sol.cpu_time,
    )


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
