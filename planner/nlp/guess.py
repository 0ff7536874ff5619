"""Initial guesses of the construction NLPs (KOMO needs a sensible start, §IV-E).

Attempt 0 is warm-started from the previous subgoal (the start configuration, and the mobile
robot's base where it last stood); each restart samples the mobile robot's base translation
uniformly around the target (§V-D.4) and leaves everything else as derived here. The crane is
never randomised: its pick (hook over the centre of mass, on the top face), lift and handover
(the element above its target) follow from the stock and target poses by inverse kinematics.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.config import NlpConfig
from planner.geometry import apply
from planner.hull import FACE_MERGE_OFFSET, Hull
from planner.nlp.construction import ConstructionNlp
from planner.nlp.ik import InverseKinematics
from planner.nlp.instance import ElementData, Polytope
from planner.robots.fleet import Robot

Array = NDArray[np.float64]

#: A face's centre, pushed this far (m) out along its normal, must be free for the face to be
#: offered to the gripper: it is then not bearing on a placed neighbour or on the ground.
FACE_PROBE = 0.03

#: The guess's lift moves the element this fraction of postLift's radius (``lift_radius``)
#: towards its handover (0: straight up).
LIFT_TOWARD = 0.8


def base_joints(robot: Robot) -> tuple[int, int]:
    """Indices of the joints that translate a mobile robot's base in x and y (§V-D.4)."""
    found = robot.base_joints()
    if found is None:
        raise ValueError(f"robot {robot.name!r} has no base translation joints along x and y")
    return found


def base_centre(robot: Robot, q: Array) -> Array:
    """(2,) where a mobile robot's base stands at ``q``: the body after its x and y joints."""
    ix, iy = base_joints(robot)
    return robot.kinematics.body_poses(q)[max(ix, iy) + 1][:2, 3]


@dataclass(frozen=True)
class Face:
    """A hull face offered for a touch: centre (3,) and outward normal (3,), world frame."""

    center: Array
    normal: Array


def free_faces(
    hull: Hull, T_world: Array, obstacles: Sequence[Polytope], ground_z: float, min_width: float
) -> list[Face]:
    """Faces of a hull at a pose, at least ``min_width`` wide, whose outside is not occupied
    by an obstacle or the ground."""
    R, p = T_world[:3, :3], T_world[:3, 3]
    V = hull.vertices
    out = []
    for plane, width in zip(hull.planes, hull.widths, strict=True):
        if width < min_width:
            continue
        on = np.abs(V @ plane[:3] - plane[3]) < FACE_MERGE_OFFSET + 1e-6
        if not on.any():
            continue
        c = R @ V[on].mean(axis=0) + p
        n = R @ plane[:3]
        probe = c + FACE_PROBE * n
        if probe[2] < ground_z + FACE_PROBE / 2:
            continue
        if any(np.all(ob.planes[:, :3] @ probe - ob.planes[:, 3] < 0) for ob in obstacles):
            continue
        out.append(Face(c, n))
    return out


def top_point(T_world: Array, hull: Hull, xy: Array) -> float:
    """Height of a hull's upper surface above ``xy`` (2,) at pose ``T_world``."""
    R, p = T_world[:3, :3], T_world[:3, 3]
    n = hull.planes[:, :3] @ R.T
    d = hull.planes[:, 3] + n @ p
    up = n[:, 2] > 1e-6
    z = (d[up] - n[up, :2] @ xy) / n[up, 2]
    return float(z.min()) if len(z) else float(p[2])


@dataclass(frozen=True)
class Guess:
    """Joint values of an initial guess.

    Attributes:
        q: agent → (T, n_dof) joint values at waypoints 1 … T.
        base_xy: (2,) the mobile robot's base position used at the placement.
    """

    q: Mapping[str, Array]
    base_xy: Array


def construction_guess(
    cnlp: ConstructionNlp,
    elements: Sequence[ElementData],
    hulls: Sequence[Hull],
    start: Mapping[str, Array],
    base_xy: Array | None,
    ik: Mapping[str, InverseKinematics],
    obstacles: Sequence[Polytope],
    ground_z: float,
    cfg: NlpConfig,
    valid: Callable[[Array, str], bool] | None = None,
    place_hint: Array | None = None,
    slings: Sequence[Array | None] | None = None,
) -> Guess:
    """The initial joint values of every waypoint (switching configurations) of the NLP.

    ``base_xy`` (2,) is the mobile robot's base translation for the placements (a restart
    sample), or None to derive it (the warm start). ``valid(q_mobile, element)`` tells
    whether a placing configuration is collision-free; ``place_hint`` (n_dof,) is a mobile
    robot configuration that places the last element (a P_pose solution). ``slings[j]``
    is the level plane (element frame) the crane's hook hangs element ``j`` from, None where
    the hook takes it on its top face (:mod:`planner.nlp.grasp`).
    """
    crane, mobile = cnlp.fleet.crane, cnlp.fleet.mobile
    ix, iy = base_joints(mobile)
    T = cnlp.komo_steps
    qc = np.zeros((T, crane.n_dof))
    qm = np.zeros((T, mobile.n_dof))
    c_prev = np.asarray(start[crane.name], dtype=float)
    m_prev = np.asarray(start[mobile.name], dtype=float)
    down = -np.array([0.0, 0.0, 1.0])
    used_xy = m_prev[[ix, iy]].copy()
    pose_only = cnlp.shape.kind == "pose"
    w_crane = np.full(crane.n_dof, 1e-6)
    w_crane[[i for i, k in enumerate(crane.joint_kinds) if k == "revolute"]] = 1.0
    for j, (e, hull) in enumerate(zip(elements, hulls, strict=True)):
        if pose_only and j < len(elements) - 1:
            continue
        last = j == len(elements) - 1
        if last and place_hint is not None:
            qm_place = np.asarray(place_hint, dtype=float)
        else:
            qm_place = _place_mobile(
                mobile,
                ik[mobile.name],
                e,
                hull,
                m_prev,
                base_xy,
                obstacles,
                ground_z,
                (ix, iy),
                valid,
                cfg.touch_min_width,
            )
        used_xy = qm_place[[ix, iy]].copy()
        if pose_only:
            qc[0] = c_prev
            qm[0] = qm_place
            break
        # The crane: hook over the centre of mass on the top at the stock, then up, then over,
        # keeping its yaw, roll and pitch so the element arrives in its target orientation.
        com_s = apply(e.T_stock, e.com[None])[0]
        tcp_pick = np.array([com_s[0], com_s[1], top_point(e.T_stock, hull, com_s[:2])])
        sling = None if slings is None else slings[j]
        if sling is not None:
            tcp_pick[2] = e.T_stock[2, 3] + sling[3]  # the plane's height above the origin
        q_pick = ik[crane.name].solve(
            tcp_pick, c_prev, approach=down, approach_weight=1.0, weights=w_crane
        )
        tgt = e.T_target
        rise = cfg.handover_clearance + 0.1
        T_hand = tgt.copy()
        T_hand[2, 3] += rise
        T_stock_inv = np.asarray(np.linalg.inv(e.T_stock), dtype=np.float64)
        tcp_local = apply(T_stock_inv, tcp_pick[None])[0]
        # Lifted, and already a step towards the handover: f_path puts the lift between the
        # pick and the handover, as far as postLift's radius lets it; a guess straight above
        # the pick left IPOPT a first step across that radius to come back from.
        toward = apply(T_hand, tcp_local[None])[0][:2] - tcp_pick[:2]
        reach = float(np.linalg.norm(toward))
        lift = np.array([0.0, 0.0, cfg.lift_clearance + 0.2])
        if reach > 1e-9:
            lift[:2] = toward / reach * min(LIFT_TOWARD * cfg.lift_radius, reach / 2)
        q_lift = ik[crane.name].solve(tcp_pick + lift, q_pick, weights=w_crane)
        q_hand = ik[crane.name].solve(apply(T_hand, tcp_local[None])[0], q_lift, weights=w_crane)
        # The mobile robot takes the element where the crane really holds it, with the grasp
        # it will place it with.
        G_c = np.linalg.solve(crane.tool_pose(q_pick), e.T_stock)
        T_e_hand = crane.tool_pose(q_hand) @ G_c
        T_tool_place = mobile.tool_pose(qm_place)
        G_m = np.linalg.solve(tgt, T_tool_place)  # T_element_tool
        T_tool_hand = T_e_hand @ G_m
        w_hand = np.full(mobile.n_dof, 1e-6)
        w_hand[[ix, iy]] = 0.1
        qm_hand = ik[mobile.name].solve(
            T_tool_hand[:3, 3],
            qm_place,
            rotation=T_tool_hand[:3, :3],
            rotation_weight=1.0,
            weights=w_hand,
        )
        base = 4 * j
        qc[base : base + 4] = [q_pick, q_lift, q_hand, q_hand]
        qm[base : base + 2] = m_prev
        qm[base + 2] = qm_hand
        qm[base + 3] = qm_place
        c_prev, m_prev = q_hand, qm_place
    return Guess({crane.name: qc, mobile.name: qm}, used_xy)


def _place_mobile(
    mobile: Robot,
    ik: InverseKinematics,
    e: ElementData,
    hull: Hull,
    previous: Array,
    sample: Array | None,
    obstacles: Sequence[Polytope],
    ground_z: float,
    base: tuple[int, int],
    valid: Callable[[Array, str], bool] | None,
    min_width: float,
) -> Array:
    """A mobile robot configuration touching a free face of the element at its target.

    Faces are tried nearest first (to the restart sample, or to where the robot stands), the
    base standing out along the face (or at the sample); the first configuration that reaches
    the face centre with the tool square to it and is collision-free wins, else the closest.
    """
    ix, iy = base
    tgt = e.T_target
    centre = apply(tgt, hull.vertices).mean(axis=0)
    faces = free_faces(hull, tgt, obstacles, ground_z, min_width)
    w = np.full(mobile.n_dof, 1e-6)
    w[[ix, iy]] = 1.0 if sample is None else 0.2
    near = previous[[ix, iy]] if sample is None else np.asarray(sample, dtype=float)
    ranked = sorted(faces, key=lambda f: _face_score(f, near)) or [
        Face(centre, np.array([0.0, 0.0, 1.0]))
    ]
    best: tuple[float, Array] | None = None
    for face in ranked[:4]:
        out = face.normal[:2]
        if np.linalg.norm(out) < 0.3:  # a top or bottom face: come from the robot's side
            out = near - centre[:2]
        out = out / max(float(np.linalg.norm(out)), 1e-9)
        if sample is None:
            bases = [face.center[:2] + out * r for r in (1.8, 2.4)]
        else:
            # The sample itself, then the point at its distance (within the arm's comfortable
            # reach) straight out from the face: a restart may land where the tool cannot
            # come square to the face, and the face's own normal is where it can.
            r = float(np.clip(np.linalg.norm(near - face.center[:2]), 1.6, 2.6))
            bases = [near, face.center[:2] + out * r]
        for xy in bases:
            ref = previous.copy()
            ref[[ix, iy]] = xy
            ref = face_towards(mobile, ref, face.center[:2], base)
            q = ik.solve(face.center, ref, approach=-face.normal, approach_weight=1.0, weights=w)
            T = mobile.tool_pose(q)
            miss = float(np.linalg.norm(T[:3, 3] - face.center))
            square = float(-(T[:3, :3] @ mobile.approach) @ face.normal)
            ok = valid is None or valid(q, e.id)
            score = miss + (0.0 if ok else 10.0) + (0.0 if square > 0.95 else 1.0)
            if miss < 0.01 and square > 0.95 and ok:
                return q
            if best is None or score < best[0]:
                best = (score, q)
    assert best is not None
    return best[1]


def face_towards(robot: Robot, q: Array, xy: Array, base: tuple[int, int]) -> Array:
    """``q`` with the robot's base yaw turned so that its tool points at ``xy`` (2,) seen from
    above, by the smallest turn the yaw joint's limits allow (a turn of 2π less when the
    smallest would pass a limit). The IK then starts facing the element: from a yaw wound up
    next to its limit (a run of placements all turning one way) it cannot turn through the
    limit, and every attempt of the bound would fail.

    The yaw joint is the first revolute joint about the vertical after the base's
    translations; ``q`` is returned unchanged when there is none, or when the tool is over
    the base (no direction to turn).
    """
    ix, iy = base
    kinds, axes = robot.joint_kinds, np.asarray(robot.axes, dtype=float)
    yaw = next(
        (
            j
            for j in range(max(ix, iy) + 1, robot.n_dof)
            if kinds[j] == "revolute" and abs(abs(axes[j][2]) - 1.0) < 1e-9
        ),
        None,
    )
    if yaw is None:
        return q
    centre = base_centre(robot, q)
    arm = robot.tool_pose(q)[:2, 3] - centre
    want = np.asarray(xy, dtype=float) - centre
    if np.linalg.norm(arm) < 0.1 or np.linalg.norm(want) < 1e-6:
        return q
    turn = math.atan2(want[1], want[0]) - math.atan2(arm[1], arm[0])
    turn = (turn + math.pi) % (2 * math.pi) - math.pi
    value = q[yaw] + turn * float(np.sign(axes[yaw][2]))
    for v in (value, value - 2 * math.pi, value + 2 * math.pi):
        if robot.lower[yaw] <= v <= robot.upper[yaw]:
            out = q.copy()
            out[yaw] = v
            return out
    return q


def _face_score(f: Face, base_xy: Array) -> float:
    reach = float(np.linalg.norm(f.center[:2] - base_xy))
    # Faces facing the base are easiest to reach; faces facing down need the arm below.
    facing = -float(f.normal[:2] @ (base_xy - f.center[:2])) / max(reach, 1e-9)
    return reach + 0.5 * facing + (0.5 if f.normal[2] < -0.5 else 0.0)
