"""Independent replay of a plan (``montage.plan/1``): collisions, limits, grasps, final poses.

The bounds of §III-B and §IV-D/F check their own answers in their own model (convex hulls,
capsules, switching configurations). This module checks a finished :class:`~planner.plan.Plan`
against the design without any of that: both agents' trajectories are interpolated linearly
between their samples and replayed at states spaced so that no point of any robot shape or
held element moves more than ``VerifyConfig.max_step`` between two checked states; at each,
coal tests the *exact* geometry — the robot file's primitives (the crane's rope included), the
elements' triangle meshes (held, waiting at the stock, placed) and the ground plane. It also
checks joint limits, that a held element follows its gripper rigidly (the grasp windows are
contiguous, the tool touches the element where it takes it, both holders agree at a handover),
that every element ends at its target pose, and that each step starts where the previous one
ended. Every violation is reported with its step, time, bodies and depth.

Touch is not collision: overlaps up to the tolerances count as contact. A tool may overlap the
element it takes or releases only while it is in contact with it around that instant (a hook
resting on a sloping face sinks into it; :func:`~planner.contact_rules.contact_run`), and no
more than :data:`~planner.contact_rules.CONTACT_SLACK` deeper than at that instant; once
apart — farther than the touch band — it must stay clear.

This module owns the replay only. The exact geometry and coal come from :mod:`planner.meshes`,
the contact rule from :mod:`planner.contact_rules`, the spacing of the checked states from
:mod:`planner.sampling` and the plan's embedded fleet from :mod:`planner.robots.serialize`. The
path bounds (:mod:`planner.bounds.full`) share the first three, so they check paths by the
replay's rules.
"""

from __future__ import annotations

import itertools
import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from planner.contact_rules import CONTACT_SLACK, contact_run, tool_distance
from planner.design import Design
from planner.geometry import pose_to_matrix
from planner.meshes import (
    CollisionObject,
    ElementMeshes,
    aabb,
    box_object,
    collision_object,
    ground_object,
    penetration,
    place,
    primitive_geometry,
)
from planner.plan import Plan, PlanStep
from planner.robots.fleet import GROUND_NAME, Fleet, Robot
from planner.robots.serialize import fleet_from_dict
from planner.robots.shapes import Shape
from planner.sampling import densify, interpolate, robot_points

Array = NDArray[np.float64]
log = logging.getLogger(__name__)

ViolationKind = Literal[
    "collision", "joint_limit", "grasp", "handover", "target", "continuity", "plan"
]


@dataclass(frozen=True)
class VerifyConfig:
    """Tolerances of the replay (metres, radians).

    The replay's own, not a branch of :class:`planner.config.PlannerConfig`: it is a second
    opinion on a plan, so it shares none of the planner's settings — a tolerance loosened for
    the bounds must not loosen the check of what they produced."""

    max_step: float = 0.01
    """No point of a robot shape or held element moves more than this (m) between two checked
    states (chord between consecutive states, measured on the corners of each shape's box)."""

    robot_tolerance: float = 3e-3
    """A robot shape may overlap anything by this much (m): touching is not colliding."""

    element_tolerance: float = 5e-3
    """The same for an element against an element, the ground or a keep-out zone (m): the
    design loader accepts overlaps of this depth between neighbours as touching."""

    touch_tolerance: float = 3e-3
    """A tool takes an element by touch: its tool point is this close (m) to the mesh, on
    either side — the band of ``robot_tolerance``, in which a tool touches and does not
    collide."""

    grasp_tolerance: float = 1e-3
    """Both holders of a handover agree on the element's pose within this (m, rad)."""

    target_tolerance: float = 1e-3
    """An element ends this close (m, rad) to its target pose."""

    limit_tolerance: float = 1e-6
    """Joint values may exceed their limits by this (m or rad)."""

    continuity_tolerance: float = 1e-6
    """A step starts this close (per joint) to where the previous one ended."""


@dataclass(frozen=True)
class Violation:
    """One thing wrong with a plan.

    Attributes:
        kind: ``collision``, ``joint_limit``, ``grasp``, ``handover``, ``target``,
            ``continuity`` or ``plan`` (the plan is malformed).
        step: index of the step in ``Plan.steps``.
        element: the step's element.
        time: seconds from the start of the step (of the worst state of a collision run).
        bodies: the bodies involved: ``crane/hook`` (robot shape), ``held:ID`` (the step's
            element while held), ``stock:ID`` (waiting at the stock), ``element:ID`` (placed),
            ``keep-out:NAME``, ``@ground``, or a joint ``crane.z``.
        depth: penetration depth (m) of a collision, else the size of the error (m or rad).
        detail: the violation in words.
        t_end: end of the run of consecutive states with this violation (= ``time`` for one).
    """

    kind: ViolationKind
    step: int
    element: str
    time: float
    bodies: tuple[str, ...]
    depth: float
    detail: str
    t_end: float


@dataclass(frozen=True)
class VerifyReport:
    """The outcome of a replay.

    Attributes:
        ok: no violation.
        violations: every violation, by step and time.
        steps: steps replayed.
        states: states checked for collisions.
        max_step: the replay's spacing (m).
        wall_time: seconds.
    """

    ok: bool
    violations: tuple[Violation, ...]
    steps: int
    states: int
    max_step: float
    wall_time: float

    def summary(self) -> str:
        """One line per violation (or ``ok``)."""
        if self.ok:
            return f"ok: {self.steps} steps, {self.states} states checked"
        return "\n".join(
            f"step {v.step} ({v.element}) t={v.time:.3f}s {v.kind}: {v.detail}"
            for v in self.violations
        )


# ---- the replay ------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Window:
    """One holding window of a step: ``agent`` holds the element with grasp ``G`` (4, 4),
    ``by`` touch or hanging from its sling."""

    agent: str
    t0: float
    t1: float
    G: Array
    by: str = "touch"


#: A colliding pair of one state: (body a, body b) → depth (m).
_Hits = dict[tuple[str, str], float]


class _World:
    """The exact world of a replay: robot primitives, element meshes, ground, keep-outs."""

    def __init__(self, design: Design, fleet: Fleet, config: VerifyConfig) -> None:
        self.design, self.fleet, self.config = design, fleet, config
        self.meshes = ElementMeshes(design)
        self.geoms = {
            (r.name, s.name): primitive_geometry(s) for r in fleet.robots for s in r.shapes
        }
        self.objs = {k: collision_object(g) for k, g in self.geoms.items()}
        self.ground_z = float(design.site.ground_z)
        self.ground = ground_object(self.ground_z)
        self.keep_outs: list[tuple[str, Array, CollisionObject]] = []
        for k in design.site.keep_out:
            lo, hi = np.asarray(k.min, dtype=float), np.asarray(k.max, dtype=float)
            obj = box_object(lo, hi)
            self.keep_outs.append((f"keep-out:{k.name}", np.stack([lo, hi]), obj))
        self.placed: list[str] = []
        self.boxes = np.zeros((0, 2, 3))
        self.self_pairs = {r.name: _self_pairs(r) for r in fleet.robots}

    def place(self, element_id: str) -> None:
        """Put an element into the world at its target pose."""
        self.placed.append(element_id)
        box = self.design.element(element_id).aabb_world
        self.boxes = np.concatenate([self.boxes, box[None]])

    def near(self, box: Array) -> list[str]:
        """Placed elements whose box meets ``box`` (2, 3)."""
        if not self.placed:
            return []
        ok = np.all(self.boxes[:, 0] <= box[1], axis=1) & np.all(self.boxes[:, 1] >= box[0], axis=1)
        return [self.placed[i] for i in np.flatnonzero(ok)]

    def hits(
        self,
        state: Mapping[str, Array],
        element: str,
        T_element: Array,
        element_name: str,
        holders: Sequence[str],
    ) -> _Hits:
        """Every pair colliding deeper than its tolerance in one state, with its depth."""
        tol_r, tol_e = self.config.robot_tolerance, self.config.element_tolerance
        out: _Hits = {}
        shapes: list[tuple[Robot, Shape, Array, Array]] = []
        for r in self.fleet.robots:
            bodies = r.kinematics.body_poses(state[r.name])
            for s in r.shapes:
                T = bodies[s.link] @ s.T_link_shape
                obj = self.objs[(r.name, s.name)]
                place(obj, T)
                shapes.append((r, s, T, aabb(obj)))
        corners = self.meshes.corners(element) @ T_element[:3, :3].T + T_element[:3, 3]
        e_box = np.stack([corners.min(axis=0), corners.max(axis=0)])
        for r, s, T, box in shapes:
            name = f"{r.name}/{s.name}"
            geom, obj = self.geoms[(r.name, s.name)], self.objs[(r.name, s.name)]
            for eid in self.near(box):
                T_e = self.design.element(eid).T_world_element
                d = self.meshes.shape_element(geom, T, eid, T_e, tol_r)
                if d is not None:
                    out[(name, f"element:{eid}")] = d
            held_by_me = r.name in holders and s.name in r.tool_shapes
            if not held_by_me and _overlap(box, e_box):
                d = self.meshes.shape_element(geom, T, element, T_element, tol_r)
                if d is not None:
                    out[(name, element_name)] = d
            ground_ok = frozenset((s.name, GROUND_NAME)) in r.allowed
            if not ground_ok and box[0, 2] < self.ground_z + tol_r:
                d = penetration(obj, self.ground, tol_r)
                if d is not None:
                    out[(name, GROUND_NAME)] = d
            for kname, kbox, kobj in self.keep_outs:
                if _overlap(box, kbox):
                    d = penetration(obj, kobj, tol_r)
                    if d is not None:
                        out[(name, kname)] = d
        for i, (ra, sa, _, ba) in enumerate(shapes):
            for rb, sb, _, bb in shapes[i + 1 :]:
                if ra is rb and (sa.name, sb.name) not in self.self_pairs[ra.name]:
                    continue
                if not _overlap(ba, bb):
                    continue
                d = penetration(self.objs[(ra.name, sa.name)], self.objs[(rb.name, sb.name)], tol_r)
                if d is not None:
                    out[(f"{ra.name}/{sa.name}", f"{rb.name}/{sb.name}")] = d
        for eid in self.near(e_box):
            T_e = self.design.element(eid).T_world_element
            d = self.meshes.element_pair(element, T_element, eid, T_e, tol_e)
            if d is not None:
                out[(element_name, f"element:{eid}")] = d
        V = self.design.element(element).vertices @ T_element[:3, :3].T + T_element[:3, 3]
        below = self.ground_z - float(V[:, 2].min())
        if below > tol_e:
            out[(element_name, GROUND_NAME)] = below
        for kname, kbox, kobj in self.keep_outs:
            if _overlap(e_box, kbox):
                d = penetration(self.meshes.object(element, T_element), kobj, tol_e)
                if d is not None:
                    out[(element_name, kname)] = d
        return out

    def tool_distance(
        self, state: Mapping[str, Array], robot: str, shape: str, element: str, T_e: Array
    ) -> float:
        """Signed distance (m; ≤ 0 overlapping) of a robot shape from an element's mesh."""
        geom = self.geoms[(robot, shape)]
        r = self.fleet.robot(robot)
        return tool_distance(self.meshes, geom, r, shape, state[robot], element, T_e)


def _overlap(a: Array, b: Array) -> bool:
    return bool(np.all(a[0] <= b[1]) and np.all(b[0] <= a[1]))


def _self_pairs(r: Robot) -> set[tuple[str, str]]:
    """Shape pairs of one robot that may not touch (different bodies, not allowed)."""
    out = set()
    for i, a in enumerate(r.shapes):
        for b in r.shapes[i + 1 :]:
            if a.link != b.link and frozenset((a.name, b.name)) not in r.allowed:
                out.add((a.name, b.name))
    return out


def _angle(R: Array) -> float:
    return float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)))


@dataclass
class _StepReplay:
    """Replays one step; collects its violations (scratch of :func:`verify_plan`)."""

    world: _World
    index: int
    step: PlanStep
    config: VerifyConfig
    violations: list[Violation] = field(default_factory=list)

    def add(
        self,
        kind: ViolationKind,
        t: float,
        bodies: tuple[str, ...],
        depth: float,
        detail: str,
        t_end: float | None = None,
    ) -> None:
        self.violations.append(
            Violation(
                kind,
                self.index,
                self.step.element,
                t,
                bodies,
                depth,
                detail,
                t if t_end is None else t_end,
            )
        )

    def trajectories(self, previous: Mapping[str, Array]) -> tuple[Array, dict[str, Array]] | None:
        """The step's common time grid (n,) and agent → (n, n_dof) joint values."""
        fleet = self.world.fleet
        given = {tr.agent: tr for tr in self.step.trajectories}
        for name in given:
            if name not in {r.name for r in fleet.robots}:
                self.add("plan", 0.0, (name,), 0.0, f"trajectory of unknown agent {name!r}")
        grids = []
        for r in fleet.robots:
            tr = given.get(r.name)
            if tr is None:
                continue
            t, q = np.asarray(tr.t, dtype=float), np.asarray(tr.q, dtype=float)
            if q.ndim != 2 or q.shape != (len(t), r.n_dof) or len(t) == 0:
                self.add(
                    "plan",
                    0.0,
                    (r.name,),
                    0.0,
                    f"{r.name}'s trajectory has shape {q.shape}, want ({len(t)}, {r.n_dof})",
                )
                return None
            if np.any(np.diff(t) < 0):
                self.add("plan", 0.0, (r.name,), 0.0, f"{r.name}'s times decrease")
                return None
            grids.append(t)
        extra = [w for h in self.step.holding for w in (h.t_start, h.t_end)]
        t_all = np.unique(np.concatenate([*grids, np.asarray(extra, dtype=float), [0.0]]))
        q_all: dict[str, Array] = {}
        for r in fleet.robots:
            tr = given.get(r.name)
            if tr is None:
                # An agent with no trajectory stays where it was.
                q_all[r.name] = np.repeat(np.asarray(previous[r.name])[None], len(t_all), axis=0)
                continue
            t, q = np.asarray(tr.t, dtype=float), np.asarray(tr.q, dtype=float)
            q_all[r.name] = (
                q[[0]].repeat(len(t_all), 0) if len(t) == 1 else interpolate(t_all, t, q)
            )
        return t_all, q_all

    def limits_and_continuity(
        self, t: Array, q: Mapping[str, Array], previous: Mapping[str, Array] | None
    ) -> None:
        """Joint limits at every sample; the first sample equals the previous step's last."""
        cfg = self.config
        for r in self.world.fleet.robots:
            Q = q[r.name]
            over = np.maximum(r.lower - Q, Q - r.upper)
            for j, name in enumerate(r.joint_names):
                bad = np.flatnonzero(over[:, j] > cfg.limit_tolerance)
                for run in _runs(bad):
                    k = run[int(np.argmax(over[run, j]))]
                    self.add(
                        "joint_limit",
                        float(t[k]),
                        (f"{r.name}.{name}",),
                        float(over[k, j]),
                        f"{r.name}.{name} = {Q[k, j]:.4f} outside "
                        f"[{r.lower[j]:.4f}, {r.upper[j]:.4f}]",
                        float(t[run[-1]]),
                    )
            if previous is not None:
                jump = float(np.max(np.abs(Q[0] - previous[r.name])))
                if jump > cfg.continuity_tolerance:
                    self.add(
                        "continuity",
                        0.0,
                        (r.name,),
                        jump,
                        f"{r.name} starts {jump:.4g} (m or rad) from where the previous step ended",
                    )

    def windows(self) -> list[_Window]:
        """The holding windows, by start time."""
        out = []
        for h in self.step.holding:
            G = pose_to_matrix(h.grasp_position, h.grasp_quaternion_wxyz)
            out.append(_Window(h.agent, float(h.t_start), float(h.t_end), G, h.by))
        return sorted(out, key=lambda w: (w.t0, w.t1))


def _runs(idx: NDArray[np.int64]) -> list[NDArray[np.int64]]:
    """Split sorted indices into runs of consecutive values."""
    if len(idx) == 0:
        return []
    cuts = np.flatnonzero(np.diff(idx) > 1) + 1
    return list(np.split(idx, cuts))


def _tool(fleet: Fleet, agent: str, q: Array) -> Array:
    return fleet.robot(agent).tool_pose(q)


def verify_plan(
    plan: Plan,
    design: Design,
    fleet: Fleet | None = None,
    config: VerifyConfig | None = None,
    *,
    placed: Sequence[str] = (),
    start: Mapping[str, Array] | None = None,
) -> VerifyReport:
    """Replay a plan against a design; every violation, none when the plan is sound.

    ``fleet`` defaults to the robots embedded in the plan (:func:`fleet_from_dict`), else the
    design's default fleet. ``placed`` are elements standing before the first step (a plan
    that continues another), ``start`` (agent → (n_dof,)) where the agents are then; without
    it the first step's start is not checked for continuity.
    """
    t_start = time.perf_counter()
    cfg = config or VerifyConfig()
    if fleet is None:
        if plan.robots:
            fleet = fleet_from_dict(plan.robots, design)
        else:
            from planner.robots.fleet import load_fleet

            log.warning("the plan embeds no robots: replaying with the design's default fleet")
            fleet = load_fleet(design)
    world = _World(design, fleet, cfg)
    for eid in placed:
        world.place(eid)
    violations: list[Violation] = []
    previous: dict[str, Array] | None = (
        None if start is None else {a: np.asarray(v, dtype=float) for a, v in start.items()}
    )
    # A continued plan: the last placed element was let go by the agent that places (the
    # mobile robot), which may still touch it.
    released: tuple[str, str] | None = None
    if placed and any(r.role == "mobile" for r in fleet.robots):
        released = (fleet.mobile.name, placed[-1])
    states = 0
    known = {e.id for e in design.elements}
    for i, step in enumerate(plan.steps):
        sr = _StepReplay(world, i, step, cfg)
        if step.element not in known:
            sr.add(
                "plan", 0.0, (step.element,), 0.0, f"element {step.element!r} is not in the design"
            )
            violations += sr.violations
            continue
        if step.element in world.placed:
            sr.add("plan", 0.0, (step.element,), 0.0, f"element {step.element!r} is placed twice")
        grid = sr.trajectories(previous or fleet.home())
        if grid is None:
            violations += sr.violations
            continue
        t, q = grid
        sr.limits_and_continuity(t, q, previous)
        states += _replay_motion(sr, t, q, released)
        violations += sr.violations
        previous = {name: v[-1].copy() for name, v in q.items()}
        world.place(step.element)
        ws = sr.windows()
        released = (ws[-1].agent, step.element) if ws else None
    return VerifyReport(
        not violations,
        tuple(violations),
        len(plan.steps),
        states,
        cfg.max_step,
        time.perf_counter() - t_start,
    )


def _replay_motion(
    sr: _StepReplay, t: Array, q: Mapping[str, Array], released: tuple[str, str] | None
) -> int:
    """Grasps, handovers, final pose and collisions of one step; returns states checked."""
    world, cfg, fleet = sr.world, sr.config, sr.world.fleet
    eid = sr.step.element
    target = world.design.element(eid).T_world_element
    ws = sr.windows()

    def state_at(time_: float) -> dict[str, Array]:
        return {
            a: np.array([np.interp(time_, t, q[a][:, j]) for j in range(q[a].shape[1])]) for a in q
        }

    if not ws:
        sr.add("plan", 0.0, (eid,), 0.0, f"nobody holds {eid!r}: it cannot reach its target")
        return 0
    for a, b in itertools.pairwise(ws):
        if b.t0 > a.t1 + 1e-9:
            sr.add(
                "grasp",
                a.t1,
                (f"held:{eid}",),
                b.t0 - a.t1,
                f"{eid!r} is held by nobody from {a.t1:.3f} s to {b.t0:.3f} s",
                b.t0,
            )
    for w in ws:
        if w.t1 < w.t0:
            sr.add(
                "plan", w.t0, (w.agent,), 0.0, f"{w.agent}'s holding window ends before it starts"
            )
    first, last = ws[0], ws[-1]
    T_stock = _tool(fleet, first.agent, state_at(first.t0)[first.agent]) @ first.G
    T_final = _tool(fleet, last.agent, state_at(last.t1)[last.agent]) @ last.G

    def pose(time_: float, state: Mapping[str, Array]) -> tuple[Array, str, list[str]]:
        if time_ < first.t0:
            return T_stock, f"stock:{eid}", []
        if time_ > last.t1:
            return T_final, f"element:{eid}", []
        holding = [w for w in ws if w.t0 - 1e-9 <= time_ <= w.t1 + 1e-9]
        if not holding:  # a gap, reported above: the element stays where it was let go
            before = max((w for w in ws if w.t1 < time_), key=lambda w: w.t1)
            s = state_at(before.t1)
            return _tool(fleet, before.agent, s[before.agent]) @ before.G, f"held:{eid}", []
        h = holding[0]
        return (
            _tool(fleet, h.agent, state[h.agent]) @ h.G,
            f"held:{eid}",
            [w.agent for w in holding],
        )

    # Rigid grasps: the tool touches the element where it takes it and lets it go, and two
    # holders agree on where it is.
    for w in ws:
        for when in (w.t0, w.t1):
            s = state_at(when)
            T_e = _tool(fleet, w.agent, s[w.agent]) @ w.G
            tcp = _tool(fleet, w.agent, s[w.agent])[:3, 3]
            gap = world.meshes.point_distance(eid, T_e, tcp)
            drop = fleet.robot(w.agent).sling_drop
            if w.by == "sling" and drop is not None:
                if gap < drop - cfg.touch_tolerance:
                    sr.add(
                        "grasp",
                        when,
                        (f"{w.agent}/tool", f"held:{eid}"),
                        drop - gap,
                        f"{w.agent}'s hook is {gap * 1e3:.1f} mm above {eid!r}, which hangs "
                        f"from its sling {drop * 1e3:.0f} mm below it",
                    )
                continue
            if gap > cfg.touch_tolerance:
                sr.add(
                    "grasp",
                    when,
                    (f"{w.agent}/tool", f"held:{eid}"),
                    gap,
                    f"{w.agent}'s tool is {gap * 1e3:.1f} mm from {eid!r}, which it holds by touch",
                )
    for a, b in itertools.pairwise(ws):
        if b.t0 <= a.t1 + 1e-9:
            s = state_at(b.t0)
            Ta = _tool(fleet, a.agent, s[a.agent]) @ a.G
            Tb = _tool(fleet, b.agent, s[b.agent]) @ b.G
            err = max(
                float(np.linalg.norm(Ta[:3, 3] - Tb[:3, 3])), _angle(Ta[:3, :3].T @ Tb[:3, :3])
            )
            if err > cfg.grasp_tolerance:
                sr.add(
                    "handover",
                    b.t0,
                    (a.agent, b.agent),
                    err,
                    f"{a.agent} and {b.agent} hold {eid!r} {err * 1e3:.2f} mm / mrad apart",
                )
    err_p = float(np.linalg.norm(T_final[:3, 3] - target[:3, 3]))
    err_r = _angle(T_final[:3, :3].T @ target[:3, :3])
    if max(err_p, err_r) > cfg.target_tolerance:
        sr.add(
            "target",
            last.t1,
            (f"element:{eid}",),
            max(err_p, err_r),
            f"{eid!r} ends {err_p * 1e3:.2f} mm and {err_r * 1e3:.2f} mrad off its target",
        )

    # Collisions at states no probe point moves more than max_step apart.
    robot_probe = robot_points(fleet)
    corners = world.meshes.corners(eid)

    def probe(time_: float, state: Mapping[str, Array]) -> Array:
        T_e = pose(time_, state)[0]
        return np.concatenate([robot_probe(state), corners @ T_e[:3, :3].T + T_e[:3, 3]])

    td, qd = densify(t, q, probe, cfg.max_step)
    hits: list[_Hits] = []
    for k, time_ in enumerate(td):
        state = {a: qd[a][k] for a in qd}
        T_e, name, holders = pose(float(time_), state)
        hits.append(world.hits(state, eid, T_e, name, holders))
    events: list[tuple[str, str, float]] = []
    for w in ws:
        events += [(w.agent, eid, w.t0), (w.agent, eid, w.t1)]
    if released is not None:
        events.append((released[0], released[1], 0.0))

    def distance(p: tuple[str, str], element: str, k: int) -> float:
        """Signed distance (m) of the tool of pair ``p`` from ``element`` at state ``k``."""
        state = {a: qd[a][k] for a in qd}
        if element == eid:
            T_e = pose(float(td[k]), state)[0]
        else:  # the element the previous step let go of
            T_e = world.design.element(element).T_world_element
        robot, shape = p[0].split("/", 1)
        return world.tool_distance(state, robot, shape, element, T_e)

    def in_contact(p: tuple[str, str], element: str, limit: float, k: int) -> bool:
        """Is the tool of pair ``p`` in contact with ``element`` at state ``k``: within the
        touch band, and overlapping it no deeper than ``limit``? (The signed distance of
        :meth:`ElementMeshes.shape_distance`: exact for the round tools.)"""
        d = distance(p, element, k)
        return d <= cfg.robot_tolerance and -d <= limit

    for agent, element, when in events:
        tools = {f"{agent}/{s}" for s in fleet.robot(agent).tool_shapes}
        k0 = int(np.argmin(np.abs(td - when)))
        pairs = {p for h in hits for p in h if p[0] in tools and p[1].split(":", 1)[-1] == element}
        for p in pairs:
            limit = max(0.0, -distance(p, element, k0)) + CONTACT_SLACK
            for direction in (1, -1):
                touched = partial(in_contact, p, element, limit)
                for k in contact_run(k0, direction, len(hits), touched):
                    hits[k].pop(p, None)
    runs: dict[tuple[str, str], list[int]] = {}
    for k, h in enumerate(hits):
        for p in h:
            runs.setdefault(p, []).append(k)
    for p, ks in runs.items():
        for run in _runs(np.asarray(ks)):
            k = int(run[int(np.argmax([hits[j][p] for j in run]))])
            d = hits[k][p]
            sr.add(
                "collision",
                float(td[k]),
                p,
                d,
                f"{p[0]} hits {p[1]} ({d * 1e3:.1f} mm deep)",
                float(td[run[-1]]),
            )
    sr.violations.sort(key=lambda v: (v.time, v.kind))
    return len(td)
