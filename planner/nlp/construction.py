"""P_pose and P_seq of a construction skeleton as KOMO NLPs (paper §III-B, Tables I–II, eq. (3)).

One :class:`ConstructionNlp` is compiled per :class:`NlpShape` (bound kind, number of elements,
padded hull sizes, obstacle slots) and solved for every element with new parameters: the
elements' hulls, stock and target poses, the start configuration, and per waypoint the
obstacles nearest to what moves there.

Modes and predicates (Table II): ``pick`` — the crane's tool *touches* the element at the stock
(on its surface, pushing along its approach axis, above the centre of mass so it hangs level)
and holds it from then on (*stable*: the grasp is the relative pose at that instant, carried
unchanged); ``liftUp`` — *postLift*, the element's lowest point above the stock floor, over
the stock area;
``handover`` — the mobile robot's tool *touches* it while the crane holds it *preHandover*,
above its target; the mobile robot holds it from then on; ``place`` — *fitPose*, the element's
pose equals its target's. P_pose keeps only the final configuration: the mobile robot touching
the last element at its target, with a free grasp. A touch keeps every tool capsule behind the
touched plane within the grasp tolerance (:func:`tool_clear_rows`); the crane's plane is a face
its hook meets squarely, or the level plane of its sling above the element
(:mod:`planner.nlp.grasp`). Collision rows are those of :mod:`planner.nlp.features`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from planner.config import NlpConfig
from planner.logic import ELEMENT_ACTIONS, Skeleton
from planner.nlp import features as ft
from planner.nlp.komo import AgentVars, KomoBuilder, KomoNlp
from planner.nlp.pairs import robot_pair_rows, robot_pair_slots, self_pairs, self_rows
from planner.robots.fk import SymbolicKinematics
from planner.robots.fleet import GROUND_NAME, Fleet, Robot

Array = NDArray[np.float64]
BoundKind = Literal["pose", "seq"]

#: Offset (m) of a padding plane: a capsule is this "far" from an empty obstacle slot, and a
#: padding face of a real obstacle is this far behind it, so neither ever binds.
PAD = 50.0


@dataclass(frozen=True)
class NlpShape:
    """What fixes a compiled NLP (one compilation per shape).

    Attributes:
        kind: ``pose`` (final configuration) or ``seq`` (switching configurations).
        n_elements: elements in the skeleton (n_h).
        n_vertices: hull vertices per element and obstacle (padded by repetition).
        n_faces: face planes per element and obstacle (padded with planes that never bind).
        robot_slots: (capsule, obstacle) pairs per waypoint and agent.
        element_slots: obstacles per waypoint and carried element (separating planes).
        robot_pairs: (crane capsule, mobile capsule) pairs per waypoint.
        element_capsules: robot capsules per waypoint and element present kept clear of it.
        steps_per_phase: waypoints per phase (1 for P_seq).
        slot_faces: face planes of the obstacle in each (capsule, obstacle) slot (0: n_faces).
        lift_keeps_off_ground: postLift and preHandover keep every vertex of the element
            above the ground by themselves (the stock floor, and every target's lowest point,
            lie less than their clearance below it): the element's rows above the ground at
            those two switches would repeat them, and are left out.
        self_rows: each robot's self-collision rows are in the NLP (the lean one leaves them
            to the exact check, see ``NlpConfig.lean_self_rows``).
    """

    kind: BoundKind
    n_elements: int
    n_vertices: int
    n_faces: int
    robot_slots: int
    element_slots: int
    robot_pairs: int
    element_capsules: int
    steps_per_phase: int = 1
    slot_faces: int = 0
    lift_keeps_off_ground: bool = False
    self_rows: bool = True


@dataclass(frozen=True)
class CapsuleDef:
    """One capsule covering a robot shape.

    Attributes:
        agent: agent name.
        shape: shape name.
        link: body index.
        a, b: (3,) axis end points in the body frame.
        radius: capsule radius.
        tool: it belongs to the tool (may touch the element the agent holds).
        ground: it must stay above the ground (not allowed to touch it).
    """

    agent: str
    shape: str
    link: int
    a: Array
    b: Array
    radius: float
    tool: bool
    ground: bool


def robot_capsules(robot: Robot) -> list[CapsuleDef]:
    """The capsules that cover a robot's shapes."""
    out = []
    for s in robot.shapes:
        segs, radii = s.covering_capsules()
        ground = frozenset((s.name, GROUND_NAME)) not in robot.allowed
        for seg, r in zip(segs, radii, strict=True):
            tool = s.name in robot.tool_shapes
            out.append(
                CapsuleDef(robot.name, s.name, s.link, seg[0], seg[1], float(r), tool, ground)
            )
    return out


@dataclass(frozen=True)
class Present:
    """An element that exists as a moving or held object at a waypoint.

    Attributes:
        index: element index in the skeleton.
        source: ``stock``, ``crane``, ``mobile`` or ``target`` (whose pose defines it).
        touching: agents whose tool touches it there (exempt tool shapes).
        moving: its pose depends on the variables (not fixed at stock or target).
    """

    index: int
    source: str
    touching: frozenset[str]
    moving: bool


@dataclass(frozen=True)
class Waypoint:
    """A waypoint of the discretised path.

    Attributes:
        t: waypoint number (1-based; 0 is the start).
        action: the action switching there, ``None`` between switches.
        element: index of that action's element, or -1.
        present: the elements that exist there as objects of the NLP.
    """

    t: int
    action: str | None
    element: int
    present: tuple[Present, ...]


@dataclass(eq=False)
class ConstructionNlp:
    """A compiled construction NLP and the maps between its vectors and the world.

    Attributes:
        shape: the shape it was compiled for.
        fleet: the fleet (fixed into the expressions: capsules, kinematics).
        komo: the compiled NLP.
        waypoints: the waypoints with their modes.
        capsules: agent → capsule list (the order of the geometry outputs).
        geometry: ``(x, p) -> (tool poses, element poses, capsule ends)`` (see :meth:`evaluate`).
        idle: agent → waypoints at which it holds still.
    """

    shape: NlpShape
    fleet: Fleet
    komo: KomoNlp
    waypoints: tuple[Waypoint, ...]
    capsules: dict[str, list[CapsuleDef]]
    geometry: ca.Function
    idle: dict[str, set[int]]

    @property
    def agents(self) -> tuple[str, str]:
        """(crane, mobile) agent names."""
        return self.fleet.crane.name, self.fleet.mobile.name

    def evaluate(self, x: Array, p: Array) -> dict[str, Array]:
        """World geometry at a solution or guess.

        Returns ``tool/{agent}`` (T, 4, 4) tool poses at waypoints 1…T, ``element/{j}``
        (T, 4, 4) element poses (NaN where absent), ``caps/{agent}`` (T, m, 2, 3) capsule ends.
        """
        out = self.geometry(x, p)
        T = self.komo_steps
        res: dict[str, Array] = {}
        i = 0
        for name in self.agents:
            res[f"tool/{name}"] = _poses(np.asarray(out[i]), T)
            i += 1
        for j in range(self.shape.n_elements):
            res[f"element/{j}"] = _poses(np.asarray(out[i]), T)
            i += 1
        for name in self.agents:
            m = len(self.capsules[name])
            # Rows are vec([A; B]) of the (6, m) stack of ends: per capsule a then b.
            res[f"caps/{name}"] = np.asarray(out[i]).reshape(T, m, 2, 3)
            i += 1
        return res

    def joint_values(self, x: Array, start: Mapping[str, Array]) -> dict[str, Array]:
        """agent → (T + 1, n_dof) joint values at the start and every waypoint of ``x``."""
        blocks = self.komo.x.index()
        out = {}
        for name in self.agents:
            rows = [np.asarray(start[name], dtype=float)]
            for t in range(1, self.komo_steps + 1):
                b = blocks.get(f"q/{name}/{t}")
                rows.append(rows[-1] if b is None else b.take(x).ravel())
            out[name] = np.vstack(rows)
        return out

    @property
    def komo_steps(self) -> int:
        """Number of waypoints T (excluding the start)."""
        return len(self.waypoints)


def _poses(flat: Array, T: int) -> Array:
    """(T, 4, 4) from T rows of [R (9, column-major), p (3)]."""
    flat = flat.reshape(T, 12)
    out = np.zeros((T, 4, 4))
    out[:, :3, :3] = flat[:, :9].reshape(T, 3, 3).transpose(0, 2, 1)
    out[:, :3, 3] = flat[:, 9:]
    out[:, 3, 3] = 1.0
    return out


def _flat(pose: ft.Pose | None) -> Any:
    if pose is None:
        return ca.DM.nan(1, 12)
    return ca.horzcat(ca.vec(pose[0]).T, pose[1].T)


def _world(pose: ft.Pose, point: Array) -> Any:
    return pose[1] + pose[0] @ ca.DM(point.reshape(3, 1))


def _skeleton_waypoints(shape: NlpShape, crane: str, mobile: str) -> tuple[Waypoint, ...]:
    n = shape.n_elements
    if shape.kind == "pose":
        return (
            Waypoint(1, "place", n - 1, (Present(n - 1, "target", frozenset({mobile}), False),)),
        )
    skel = Skeleton(tuple(str(j) for j in range(n)))
    s = shape.steps_per_phase
    wps = []
    for t in range(1, skel.n_switches * s + 1):
        k = math.ceil(t / s)
        switch = t == k * s
        present = []
        for j in range(n):
            src = skel.holder(j, k) if switch else skel.mode_after(j, k - 1)
            pick, handover = skel.switch(j, "pick"), skel.switch(j, "handover")
            place = skel.switch(j, "place")
            if src == "stock" or src == "target":
                continue
            touching = {crane} if src == "crane" else {mobile}
            if switch and k == handover:
                touching = {crane, mobile}
            if switch and k == pick:
                present.append(Present(j, "stock", frozenset({crane}), False))
            elif switch and k == place:
                # Carried by the mobile robot and held at the target by fitPose.
                present.append(Present(j, "mobile", frozenset({mobile}), False))
            else:
                present.append(Present(j, src, frozenset(touching), True))
        action = ELEMENT_ACTIONS[(k - 1) % 4] if switch else None
        wps.append(Waypoint(t, action, (k - 1) // 4 if switch else -1, tuple(present)))
    return tuple(wps)


def idle_waypoints(shape: NlpShape, crane: str, mobile: str) -> dict[str, set[int]]:
    """Waypoints at which an agent holds still (its joints are the previous waypoint's).

    An agent that takes no part in a phase waits: the mobile robot while the crane picks and
    lifts, the crane while the mobile robot places (after the handover it has let go). P_pose
    keeps both free.
    """
    if shape.kind == "pose":
        return {crane: set(), mobile: set()}
    idle: dict[str, set[int]] = {crane: set(), mobile: set()}
    s = shape.steps_per_phase
    for t in range(1, 4 * shape.n_elements * s + 1):
        action = ELEMENT_ACTIONS[(math.ceil(t / s) - 1) % 4]
        if action in ("pick", "liftUp"):
            idle[mobile].add(t)
        elif action == "place":
            idle[crane].add(t)
    return idle


def build_construction_nlp(fleet: Fleet, shape: NlpShape, cfg: NlpConfig) -> ConstructionNlp:
    """Compile the NLP of a skeleton shape for a fleet (the expensive step, done once)."""
    crane, mobile = fleet.crane, fleet.mobile
    robots = {crane.name: crane, mobile.name: mobile}
    agents = [AgentVars(r.name, r.lower, r.upper, r.weights) for r in robots.values()]
    waypoints = _skeleton_waypoints(shape, crane.name, mobile.name)
    idle = idle_waypoints(shape, crane.name, mobile.name)
    kb = KomoBuilder(agents, len(waypoints) // shape.steps_per_phase, shape.steps_per_phase, idle)
    F, V, n = shape.n_faces, shape.n_vertices, shape.n_elements
    FS = slot_faces(shape)
    SE, SR, SC = shape.element_slots, shape.robot_pairs, shape.element_capsules
    k = cfg.smooth_k
    margin = cfg.margin
    # The robots' clearance rows (capsules against obstacles, elements, each other) are
    # inequalities, inactive at most solutions; their curvature is most of the Hessian's work.
    curved = cfg.collision_curvature
    caps = {name: robot_capsules(r) for name, r in robots.items()}
    slots = {name: pair_slots(shape, len(caps[name])) for name in robots}
    pairs_self = {name: self_pairs(robots[name], caps[name]) for name in robots}
    fk = {name: SymbolicKinematics(r.model) for name, r in robots.items()}

    ground = kb.parameter("ground_z", (1, 1))
    grasp_tol = kb.parameter("grasp_tol", (1, 1))
    E: list[dict[str, Any]] = []
    for j in range(n):
        E.append(
            {
                "planes": kb.parameter(f"elem/{j}/planes", (F, 4)),
                "bias": kb.parameter(f"elem/{j}/bias", (1, 1)),
                "verts": kb.parameter(f"elem/{j}/verts", (3, V)),
                "com": kb.parameter(f"elem/{j}/com", (3, 1)),
                "stock": (
                    kb.parameter(f"elem/{j}/stock_R", (3, 3)),
                    kb.parameter(f"elem/{j}/stock_p", (3, 1)),
                ),
                "target": (
                    kb.parameter(f"elem/{j}/target_R", (3, 3)),
                    kb.parameter(f"elem/{j}/target_p", (3, 1)),
                ),
                "target_top": kb.parameter(f"elem/{j}/target_top", (1, 1)),
                "stock_z": kb.parameter(f"elem/{j}/stock_z", (1, 1)),
            }
        )
    T = len(waypoints)
    bodies: dict[str, list[Any]] = {}
    tools: dict[str, list[Any]] = {}
    for name in robots:
        bodies[name] = [None]
        tools[name] = [None]
        for t in range(1, T + 1):
            if t in idle[name] and t > 1:
                bodies[name].append(bodies[name][-1])
                tools[name].append(tools[name][-1])
                continue
            b = fk[name].body_poses(kb.q(name, t))
            bodies[name].append(b)
            tools[name].append(fk[name].frame_pose(None, "tool", b))

    # Grasps (stable): the relative pose at the instant of taking hold, kept unchanged after.
    skel = Skeleton(tuple(str(j) for j in range(n)))
    G_c: list[ft.Pose] = []
    G_m: list[ft.Pose] = []
    if shape.kind == "seq":
        for j in range(n):
            t_pick = kb.switch_step(skel.switch(j, "pick"))
            t_hand = kb.switch_step(skel.switch(j, "handover"))
            G_c.append(ft.compose(ft.inverse(tools[crane.name][t_pick]), E[j]["stock"]))
            T_hand = ft.compose(tools[crane.name][t_hand], G_c[j])
            G_m.append(ft.compose(ft.inverse(tools[mobile.name][t_hand]), T_hand))

    def element_pose(pr: Present, t: int) -> ft.Pose:
        if pr.source == "stock":
            return E[pr.index]["stock"]
        if pr.source == "target":
            return E[pr.index]["target"]
        G = G_c[pr.index] if pr.source == "crane" else G_m[pr.index]
        holder = crane.name if pr.source == "crane" else mobile.name
        return ft.compose(tools[holder][t], G)

    geo_tools: dict[str, list[Any]] = {name: [] for name in robots}
    geo_elems: list[list[Any]] = [[] for _ in range(n)]
    geo_caps: dict[str, list[Any]] = {name: [] for name in robots}

    for wp in waypoints:
        t = wp.t
        active = {name for name in robots if t not in idle[name]}
        ends: dict[str, tuple[Any, Any]] = {}
        for name in robots:
            A = ca.horzcat(*[_world(bodies[name][t][c.link], c.a) for c in caps[name]])
            B = ca.horzcat(*[_world(bodies[name][t][c.link], c.b) for c in caps[name]])
            ends[name] = (A, B)
            geo_tools[name].append(_flat(tools[name][t]))
            geo_caps[name].append(ca.vec(ca.vertcat(A, B)).T)
        poses: dict[int, ft.Pose] = {pr.index: element_pose(pr, t) for pr in wp.present}
        for j in range(n):
            geo_elems[j].append(_flat(poses.get(j)))

        # (a) robot capsules vs obstacles: pair slots (which capsule, which obstacle) filled
        # with the nearest pairs; a one-hot selector picks the capsule, so one compiled NLP
        # serves any pairing. An agent holding still was checked at the previous waypoint.
        for name in sorted(active):
            S = slots[name]
            sel = kb.parameter(f"pairs/{name}/{t}/sel", (len(caps[name]), S))
            planes = kb.parameter(f"pairs/{name}/{t}/planes", (S * FS, 4))
            bias = kb.parameter(f"pairs/{name}/{t}/bias", (S, 1))
            need = kb.parameter(f"pairs/{name}/{t}/need", (S, 1))
            As, Bs = ends[name][0] @ sel, ends[name][1] @ sel
            rows = []
            for s_ in range(S):
                P_s = planes[s_ * FS : (s_ + 1) * FS, :]
                cl = ft.capsule_clearance(As[:, s_], Bs[:, s_], P_s, k, bias[s_])
                rows.append(cl - need[s_])
            kb.constrain(f"clear/{name}/{t}", ca.vertcat(*rows), curvature=curved)

        # (b) carried elements vs the obstacles near them (separating planes), and the ground
        for pr in wp.present:
            if not pr.moving:
                continue
            Tw = poses[pr.index]
            verts_w = ft.to_world(Tw, E[pr.index]["verts"])
            obs = kb.parameter(f"eslots/{t}/{pr.index}/verts", (3, SE * V))
            on = kb.parameter(f"eslots/{t}/{pr.index}/active", (SE, 1))
            lo = [-1.0, -1.0, -1.0, -math.inf] * SE
            hi = [1.0, 1.0, 1.0, math.inf] * SE
            sep = kb.variable(f"sep/{t}/{pr.index}", (4, SE), lo, hi)
            if cfg.separation_weight > 0:
                # The planes are certificates with no cost of their own: without this pull
                # to their guess they drift along the flat directions their rows leave.
                ref = kb.parameter(f"sepref/{t}/{pr.index}", (4, SE))
                kb.cost(sep - ref, cfg.separation_weight)
            rows = []
            norms = []
            for s_ in range(SE):
                w, c0 = sep[:3, s_], sep[3, s_]
                block = ft.separating_plane(
                    w, c0, verts_w, obs[:, s_ * V : (s_ + 1) * V], margin / 2
                )
                # An empty slot's rows are far from binding (not 0 >= 0, which leaves IPOPT
                # a slack it must hold at its bound).
                rows.append(on[s_] * ca.vec(block) + (1 - on[s_]) * PAD)
                norms.append(ca.dot(w, w))
            kb.constrain(f"sepnorm/{t}/{pr.index}", ca.vertcat(*norms), -math.inf, 1.0)
            kb.constrain(
                f"separate/{t}/{pr.index}", ca.vertcat(*rows), curvature=cfg.separation_curvature
            )
            implied = (
                shape.lift_keeps_off_ground
                and wp.element == pr.index
                and wp.action in ("liftUp", "handover")
            )
            if not implied:
                kb.constrain(f"above_ground/{t}/{pr.index}", verts_w[2, :] - ground)

        # (c) robot capsules vs the elements present: the nearest capsules (tool shapes of a
        # holder excepted, chosen by the host) in the element's frame.
        allA = ca.horzcat(*[ends[nm][0] for nm in robots])
        allB = ca.horzcat(*[ends[nm][1] for nm in robots])
        m_all = int(allA.shape[1])
        for pr in wp.present:
            Tw = poses[pr.index]
            sel = kb.parameter(f"ecaps/{t}/{pr.index}/sel", (m_all, SC))
            need = kb.parameter(f"ecaps/{t}/{pr.index}/need", (SC, 1))
            As, Bs = ft.to_local(Tw, allA @ sel), ft.to_local(Tw, allB @ sel)
            rows = []
            for s_ in range(SC):
                cl = ft.capsule_clearance(
                    As[:, s_], Bs[:, s_], E[pr.index]["planes"], k, E[pr.index]["bias"]
                )
                rows.append(cl - need[s_])
            kb.constrain(f"clear_element/{t}/{pr.index}", ca.vertcat(*rows), curvature=curved)

        # (d) capsules that may not touch the ground stay above it
        rows = []
        for name in sorted(active):
            for i, c in enumerate(caps[name]):
                if c.ground:
                    A, B = ends[name]
                    rows += [A[2, i] - c.radius - ground, B[2, i] - c.radius - ground]
        if rows:
            kb.constrain(f"ground/{t}", ca.vertcat(*rows))

        # (e) crane vs mobile robot: pair slots of one capsule each; the sampled points (ends
        # and middle) of each against the other's axis.
        if active:
            mc, mm = len(caps[crane.name]), len(caps[mobile.name])
            rslots = robot_pair_slots(kb, f"rpairs/{t}", mc, mm, SR)
            rows = robot_pair_rows(ends[crane.name], ends[mobile.name], rslots)
            kb.constrain(f"robots/{t}", ca.vertcat(*rows), curvature=curved)

        # (f) self-collision: capsules of the same robot on different bodies that may not
        # touch, sampled points of each against the other's axis (as in (e)).
        for name in sorted(active):
            A, B = ends[name]
            used = pairs_self[name] if shape.self_rows else []
            rows = self_rows(A, B, caps[name], used, margin)
            if rows:
                kb.constrain(f"self/{name}/{t}", ca.vertcat(*rows), curvature=curved)

        # Switch constraints of the action at this waypoint (Table II).
        if wp.action is not None:
            j = wp.element
            face = _switch_rows(kb, wp, j, t, E[j], poses.get(j), tools, robots, crane, mobile, cfg)
            if face is not None:
                agent = crane if wp.action == "pick" else mobile
                pose = poses.get(j)
                assert pose is not None
                tool_clear_rows(kb, f"touch/{wp.action}/{j}", face, pose, ends[agent.name],
                                caps[agent.name], grasp_tol)  # fmt: skip

    kb.path_cost(cfg.path_weight, order=1)
    name = f"{shape.kind}_{n}"
    komo = kb.build(
        name,
        {
            "max_iter": cfg.ipopt_max_iter,
            "tol": cfg.ipopt_tol,
            "constr_viol_tol": cfg.ipopt_constr_viol_tol,
            "acceptable_tol": max(1e-4, cfg.ipopt_tol),
            "acceptable_constr_viol_tol": cfg.ipopt_constr_viol_tol,
            "mu_strategy": "monotone",
            "mu_init": cfg.ipopt_mu_init,
            "constr_mult_init_max": (
                cfg.ipopt_constr_mult_init_max if shape.kind == "seq" else 1000.0  # IPOPT's
            ),
            "max_wall_time": cfg.ipopt_max_wall_time,
            "max_cpu_time": cfg.ipopt_max_cpu_time,
            "print_level": cfg.ipopt_print_level,
            **({"print_timing_statistics": "yes"} if cfg.ipopt_print_level >= 5 else {}),
            **dict(cfg.ipopt_options),
        },
        None if cfg.compile_dir is None else Path(cfg.compile_dir),
        casadi=dict(cfg.solver_options),
    )
    outs = [ca.vertcat(*geo_tools[nm]) for nm in robots]
    outs += [ca.vertcat(*geo_elems[j]) for j in range(n)]
    outs += [ca.vertcat(*geo_caps[nm]) for nm in robots]
    geometry = ca.Function("geometry", [kb.x_vector(), kb.p_vector()], outs)
    return ConstructionNlp(shape, fleet, komo, waypoints, caps, geometry, idle)


def lean_shape(shape: NlpShape, cfg: NlpConfig) -> NlpShape:
    """The shape with the lean slot counts of ``cfg`` (the same shape when they are 0)."""
    if not (cfg.lean_obstacle_slots and cfg.lean_element_slots):
        return shape
    return replace(
        shape,
        robot_slots=min(shape.robot_slots, cfg.lean_obstacle_slots),
        element_slots=min(shape.element_slots, cfg.lean_element_slots),
        robot_pairs=min(shape.robot_pairs, max(1, cfg.lean_robot_pairs)),
        element_capsules=min(shape.element_capsules, max(1, cfg.lean_element_capsules)),
        self_rows=cfg.lean_self_rows,
    )


def slot_faces(shape: NlpShape) -> int:
    """Face planes per (capsule, obstacle) slot."""
    return min(shape.slot_faces, shape.n_faces) if shape.slot_faces else shape.n_faces


def pair_slots(shape: NlpShape, n_capsules: int) -> int:
    """(Capsule, obstacle) pair slots of an agent with ``n_capsules`` capsules per waypoint."""
    return min(shape.robot_slots, 3 * n_capsules)


def _switch_rows(
    kb: KomoBuilder,
    wp: Waypoint,
    j: int,
    t: int,
    e: dict[str, Any],
    pose: ft.Pose | None,
    tools: dict[str, list[Any]],
    robots: dict[str, Robot],
    crane: Robot,
    mobile: Robot,
    cfg: NlpConfig,
) -> Any:
    """The switch rows of the action at ``wp``; the touched plane's parameter when the
    action is a touch, else None."""
    k = cfg.smooth_k
    face = None
    if wp.action in ("pick", "handover", "place") and (wp.action != "place" or kb.n_phases == 1):
        agent = crane if wp.action == "pick" else mobile
        # P_seq: the place keeps the handover's grasp; P_pose: the place is a fresh touch.
        assert pose is not None
        face = _touch(kb, f"touch/{wp.action}/{j}", tools[agent.name][t], agent, pose, e, k, cfg)
        if wp.action == "pick":
            tcp = tools[agent.name][t][1]
            com_w = _world_expr(pose, e["com"])
            kb.equal(f"hang/{j}", tcp[:2] - com_w[:2])
    if pose is None:
        return face
    verts_w = ft.to_world(pose, e["verts"])
    if wp.action == "liftUp":
        kb.constrain(f"postLift/{j}", verts_w[2, :] - e["stock_z"] - cfg.lift_clearance)
        # ... and above the stock area it was picked from (Table I: X is above Y).
        d = pose[1][:2] - e["stock"][1][:2]
        kb.constrain(f"postLift_xy/{j}", ca.dot(d, d), -math.inf, cfg.lift_radius**2)
    elif wp.action == "handover":
        # Above its goal: every vertex at least the clearance above where it will end, so
        # the place is a descent from above (Table I preHandover).
        verts_t = ft.to_world(e["target"], e["verts"])
        kb.constrain(f"preHandover/{j}", verts_w[2, :] - verts_t[2, :] - cfg.handover_clearance)
        d = pose[1][:2] - e["target"][1][:2]
        kb.constrain(f"preHandover_xy/{j}", ca.dot(d, d), -math.inf, cfg.handover_radius**2)
    elif wp.action == "place" and kb.n_phases > 1:
        vee, trace = ft.rotation_error(pose[0], e["target"][0])
        kb.equal(f"fitPose/{j}", ca.vertcat(pose[1] - e["target"][1], vee))
        kb.constrain(f"fitPose_turn/{j}", trace, 1.0)
    return face


def tool_clear_rows(
    kb: KomoBuilder,
    name: str,
    face: Any,
    pose: ft.Pose,
    ends: tuple[Any, Any],
    caps: list[CapsuleDef],
    tol: Any,
) -> None:
    """A tool touches what it takes, it does not go into it (issue 24): every tool capsule of
    the touching agent on the outer side of the touched plane (``{name}/face``, the face or
    the crane's sling plane, :mod:`planner.nlp.grasp`), within ``tol``. The element lies on
    the inner side of each of its hull's planes, so this bounds the capsules' penetration
    into it; the grasp is rigid from then on, so it holds for as long as the agent holds it.
    """
    rows = []
    for i, c in enumerate(caps):
        if not c.tool:
            continue
        for end in ends:
            local = ft.to_local(pose, end[:, i])
            rows.append(face[:3].T @ local - face[3] - c.radius + tol)
    if rows:
        kb.constrain(f"{name}/clear", ca.vertcat(*rows))


def _world_expr(pose: ft.Pose, point: Any) -> Any:
    return pose[1] + pose[0] @ point


def _touch(
    kb: KomoBuilder,
    name: str,
    tool: ft.Pose,
    robot: Robot,
    pose: ft.Pose,
    e: dict[str, Any],
    k: float,
    cfg: NlpConfig,
) -> Any:
    """touch (Table I): the tool-centre point on a face of the element, pushing into it.

    The face is a parameter chosen by the host from the initial guess (the face the guessed
    tool point is on): the point lies in its plane (one linear equation in the element frame),
    at least an inset (``touch_inset``, less on narrow faces) inside its other planes, and the
    tool's approach axis points into the face within ``approach_angle_crane`` /
    ``approach_angle_mobile``. All smooth, unlike a touch on a smoothed hull. Returns the
    face's parameter.
    """
    face = kb.parameter(f"{name}/face", (4, 1))
    mask = kb.parameter(f"{name}/mask", (e["planes"].shape[0], 1))
    # Per plane: the inset times the sine of its angle to the face, the plane distance of a
    # point that far inside the face from their common edge.
    inset = kb.parameter(f"{name}/inset", (e["planes"].shape[0], 1))
    tcp_local = ft.to_local(pose, tool[1])
    kb.equal(name, face[:3].T @ tcp_local - face[3])
    others = ft.plane_values(e["planes"], tcp_local) + inset
    kb.constrain(f"{name}/inside", mask * others, -math.inf, 0.0)
    approach = pose[0].T @ (tool[0] @ ca.DM(robot.approach.reshape(3, 1)))
    angle = cfg.approach_angle_crane if robot.role == "crane" else cfg.approach_angle_mobile
    kb.constrain(f"{name}/approach", face[:3].T @ approach, -math.inf, -math.cos(angle))
    return face
