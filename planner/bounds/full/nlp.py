"""P_full's phase NLP: eq. (1) of one phase discretised with n_t waypoints (paper §III-B), built
with the KOMO builder (:mod:`planner.nlp.komo`) once per :class:`PhaseShape`.

Owns :class:`PhaseShape`, :class:`PhaseNlp` and :func:`build_phase_nlp`. The rows: squared
accelerations (f_path) at rest at both ends, the element where the mode of Tables I–II puts it
(held with P_seq's grasp, or at the stock), and collision avoidance (g_path ≤ 0) of both robots,
the crane's rope and the held element against the placed elements, keep-outs and the ground and
against each other. Formulation choices:

* The switching configurations stay where P_seq put them. P_seq already satisfied the switch
  constraints (touch, stable grasps, postLift, preHandover, fitPose) and coal accepted them, so
  the grasps are numbers and every phase is a path between two fixed configurations — the
  problem P_RRT (eq. (4)) solves with a sampler. Each phase starts and ends at rest, so the
  whole path is C¹ (C² within phases) and the K phases are independent NLPs, one compiled
  NLP per set of moving agents (the waiting agent is a parameter).
* Collision avoidance is a half-space linearisation of the signed distance, re-planned between
  solves (as TrajOpt does; the planes come from :mod:`planner.bounds.full.slots`): for each of
  the nearest (capsule, obstacle), (element, obstacle) and (capsule, element) pairs of a step,
  coal's nearest points give a plane with the obstacle behind it, and the capsule's axis ends —
  or the element's vertices — at the step's two waypoints *and half-way between* stay
  ``margin`` in front of it. The rows are linear in the points (no smoothing bias, no extra
  variables), a plane with all of them in front certifies the swept hull clear (exactly so for
  translations; for the rotations of a step, up to a quarter of the chord's sagitta), and IPOPT
  converges in tens of iterations.
* The crane against the mobile robot and each robot against itself are the capsule rows of
  :mod:`planner.nlp.pairs`, shared with P_pose and P_seq.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from planner.config import FullConfig
from planner.nlp import features as ft
from planner.nlp.construction import CapsuleDef, robot_capsules
from planner.nlp.komo import AgentVars, KomoBuilder, KomoNlp
from planner.nlp.pairs import (
    RobotPairSlots,
    robot_pair_rows,
    robot_pair_slots,
    self_pairs,
    self_rows,
)
from planner.robots.fk import SymbolicKinematics
from planner.robots.fleet import Fleet

Array = NDArray[np.float64]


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


def build_phase_nlp(
    fleet: Fleet, shape: PhaseShape, opt: FullConfig, compile_dir: str | None = None
) -> PhaseNlp:
    """Build the NLP of one phase shape with the KOMO builder (done once per shape).

    A shape of ``opt.steps`` waypoints is compiled to machine code in ``compile_dir``
    (:attr:`planner.config.NlpConfig.compile_dir`) when one is given; the smoothing solves'
    longer shapes (``opt.smooth_steps``) run in CasADi's virtual machine, since compiling
    takes minutes per shape and they are rarely needed."""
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
    rpairs: dict[int, RobotPairSlots] = {}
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
        # (e) crane vs mobile robot (planner.nlp.pairs): sampled points of one capsule against
        # the other's axis, at the waypoint and half-way through the step (the pairs of the
        # nearest waypoint)
        key_t = t1 if t1 < n else n - 1
        if key_t not in rpairs:
            mc, mm = len(caps[crane.name]), len(caps[mobile.name])
            rpairs[key_t] = robot_pair_slots(kb, f"rpairs/{key_t}", mc, mm, SR)
        rows = []
        for E in [mid_ends] + ([ends] if t1 < n else []):
            i_t = s if E is mid_ends else t1
            rows += robot_pair_rows(E[crane.name][i_t], E[mobile.name][i_t], rpairs[key_t])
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
            rows = self_rows(A, B, caps[a], self_p[a], opt.margin)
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
            # and the point is not pushed off its bounds; a cold start (a large barrier, the
            # point pushed into the interior) leaves the guess and spends iterations coming
            # back to it.
            "warm_start_init_point": "yes",
            "warm_start_bound_push": 1e-6,
            "warm_start_mult_bound_push": 1e-6,
            "mu_strategy": "monotone",
            "mu_init": 1e-4,
            "print_level": 0,
            **dict(opt.ipopt_options),
        },
        None if compile_dir is None or n != opt.steps else Path(compile_dir),
    )
    outs = [ca.vertcat(*[ca.vec(ca.vertcat(A, B)).T for A, B in ends[a]]) for a in names]
    outs.append(ca.vertcat(*[ca.horzcat(ca.vec(R).T, p.T) for R, p in poses]))
    geometry = ca.Function("geometry", [kb.x_vector(), kb.p_vector()], outs)
    return PhaseNlp(shape, komo, caps, geometry, self_p)
