"""The crane's lift-over path: up to a safe height, across, and down (a start for P_full).

P_full starts from the straight line between the switching configurations of P_seq (§IV-F).
For the crane that line is often the worst start there is: after a handover the hook hangs
low beside the structure, and the next pick is at the stock, so the straight line drags hook,
rope and load through the placed elements — metres deep at the start, where IPOPT soon
declares the NLP locally infeasible and the subgoal falls to P_RRT. A crane driver lifts
first. This module builds that path: hoist to the height at which the hook and what it holds
clear every placed element under the way (plus a clearance), travel at that height, lower.
Likewise the mobile robot, when it drives with empty hands from the face it let go of: it
backs away from its tool first and comes back in at the end. Agents without either move
straight, in step.

Pure geometry on numbers; :func:`planner.bounds.full.solve_phase` checks the path exactly
and uses it as it is when it passes, or as the NLP's start when it does not.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from planner.bounds.route import base_route
from planner.meshes import shape_box_corners
from planner.robots.fleet import Fleet, Robot

Array = NDArray[np.float64]

#: Height (m) the lowest point of the hook or its load keeps above the placed elements under
#: the way across.
CLEARANCE = 0.3

#: How far (m) a mobile robot with empty hands backs its base away from its tool before it
#: drives to the next configuration (and comes back in by at the end).
BACK_OFF = 0.6

#: Room (m) a folded mobile robot keeps above the ground under it and beside what stands
#: there, on a route round the foot of the structure (:mod:`planner.bounds.route`).
ROUTE_CLEARANCE = 0.2

#: The corridor searched for elements under the way: the boxes the hook and load sweep, grown
#: by this much (m) on every side.
CORRIDOR = 0.5


def lift_joint(robot: Robot) -> int | None:
    """Index of a leading prismatic joint that moves the robot vertically (the crane's hoist),
    or None (the mobile robot's lift comes after its base rotation and is not one)."""
    for i, a in enumerate(robot.leading_prismatic_axes()):
        if abs(a[2]) > 1 - 1e-9:
            return i
    return None


def detour_vertices(
    fleet: Fleet,
    q0: Mapping[str, Array],
    q1: Mapping[str, Array],
    moving: tuple[str, ...],
    held: Mapping[str, Array],
    boxes: Array,
    outlines: Callable[[float], Sequence[Array]] | None = None,
) -> dict[str, Array] | None:
    """agent → (m, n_dof) vertices of a lift-over (and back-off) path from ``q0`` to ``q1``,
    the same m for every agent (they move in step), or None when no moving agent needs one
    (the line passes high enough, nothing to back away from).

    Args:
        fleet: the agents.
        q0, q1: agent → (n_dof,) the phase's start and end.
        moving: the agents that move in the phase.
        held: agent → (8, 3) world corners of the box around what it holds at ``q0`` (the
            element hangs rigidly from the hook, so its depth below the tool is constant).
        boxes: (m, 2, 3) bounding boxes of the placed elements.
        outlines: height → the floor outlines ((k, 2) each) of the placed elements' parts
            below it; a folded mobile robot drives round those below its own height.
    """
    legs: dict[str, tuple[Array, Array]] = {}  # agent → (vertices, their fractions)
    for a in moving:
        r = fleet.robot(a)
        iz = lift_joint(r)
        if iz is None:
            continue
        t0, t1 = r.tool_pose(q0[a]), r.tool_pose(q1[a])
        offset = float(t0[2, 3] - q0[a][iz])  # tool height above the hoist's joint value
        below = 0.0
        reach = 0.3  # the hook block's own half width and a little
        if a in held:
            C = held[a]
            below = max(0.0, float(t0[2, 3] - C[:, 2].min()))
            reach = max(reach, float(np.max(np.linalg.norm(C[:, :2] - t0[:2, 3], axis=1))))
        lo = np.minimum(t0[:2, 3], t1[:2, 3]) - reach - CORRIDOR
        hi = np.maximum(t0[:2, 3], t1[:2, 3]) + reach + CORRIDOR
        under = (
            np.all(boxes[:, 0, :2] <= hi, axis=1) & np.all(boxes[:, 1, :2] >= lo, axis=1)
            if len(boxes)
            else np.zeros(0, dtype=bool)
        )
        if not under.any():
            continue
        top = float(boxes[under, 1, 2].max())
        z = top + CLEARANCE + below - offset
        z0, z1 = float(q0[a][iz]), float(q1[a][iz])
        if z <= min(z0, z1):
            continue  # both ends already clear the structure: the line stays above it
        z = min(max(z, z0, z1), float(r.upper[iz]))
        V = np.stack([q0[a], q0[a], q1[a], q1[a]]).astype(float)
        V[1, iz] = V[2, iz] = z
        lengths = [abs(z - z0), float(np.linalg.norm(t1[:2, 3] - t0[:2, 3])), abs(z - z1)]
        legs[a] = (V, _fractions(lengths))
    for a in moving:
        r = fleet.robot(a)
        base = r.base_joints()
        if a in legs or lift_joint(r) is not None or base is None or a in held:
            continue
        # A mobile robot with empty hands backs away from where its tool is before it
        # drives, and comes back in at the end: its arm leaves the face it let go of. With a
        # travel posture in its robot file it folds into it once clear, drives folded, and
        # unfolds before it comes back in.
        ix, iy = base
        ends = []
        for q in (q0[a], q1[a]):
            q = np.asarray(q, dtype=float)
            away = q[[ix, iy]] - r.tool_pose(q)[:2, 3]
            norm = float(np.linalg.norm(away))
            back = q.copy()
            if norm > 1e-6:
                back[[ix, iy]] += BACK_OFF * away / norm
            ends.append((q, np.clip(back, r.lower, r.upper)))
        (s0, b0), (s1, b1) = ends
        folded = [r.travel_posture(b0), r.travel_posture(b1)]
        if folded[0] is not None and folded[1] is not None:
            f0, f1 = folded[0], folded[1]
            f0[[ix, iy]], f1[[ix, iy]] = b0[[ix, iy]], b1[[ix, iy]]
            way = [f0, f1]
            if outlines is not None:
                top, radius = travel_extent(r, f0)
                corners = base_route(
                    f0[[ix, iy]],
                    f1[[ix, iy]],
                    outlines(top + ROUTE_CLEARANCE),
                    radius + ROUTE_CLEARANCE,
                )
                if corners is not None and len(corners) > 2:
                    # Round the foot: the posture stays folded, the heading turns with the
                    # distance driven.
                    d = np.concatenate(
                        [[0.0], np.cumsum(np.linalg.norm(np.diff(corners, axis=0), axis=1))]
                    )
                    way = []
                    for c, u in zip(corners, d / max(float(d[-1]), 1e-9), strict=True):
                        v = f0 + u * (f1 - f0)
                        v[[ix, iy]] = c
                        way.append(v)
            V = np.stack([s0, b0, *way, b1, s1])
        else:
            V = np.stack([s0, b0, b1, s1])
        lengths = list(np.linalg.norm(np.diff(V, axis=0), axis=1))
        if sum(lengths[:1] + lengths[-1:]) < 1e-9 and len(V) == 4:
            continue  # nothing to back away from
        legs[a] = (V, _fractions(lengths))
    if not legs:
        return None
    # The agents move in step: every agent's vertices at the union of the fractions at which
    # any agent turns (the others move straight, as on the line).
    F = np.unique(np.concatenate([f for _, f in legs.values()]))
    F = F[np.concatenate([[True], np.diff(F) > 1e-9])]
    out = {}
    for a in q0:
        if a in legs:
            V, f = legs[a]
        else:
            V = np.stack([q0[a], q1[a]]).astype(float)
            f = np.array([0.0, 1.0])
        out[a] = np.stack([np.interp(F, f, V[:, j]) for j in range(V.shape[1])], axis=1)
    return out


def _fractions(lengths: list[float]) -> Array:
    """(m + 1,) where each of m legs ends, as fractions of their total length (equal shares
    when all are zero)."""
    L = np.asarray(lengths, dtype=float)
    if L.sum() <= 1e-9:
        L = np.ones_like(L)
    f = np.concatenate([[0.0], np.cumsum(L)]) / L.sum()
    f[-1] = 1.0
    return f


def travel_extent(robot: Robot, q: Array, below: float = math.inf) -> tuple[float, float]:
    """(height of the robot's highest point, its farthest from the base axis) (m) at ``q``,
    from the boxes around its shapes (the base's x and y joints are its axis); only the
    shapes whose box reaches lower than the height ``below`` (all by default)."""
    base = robot.base_joints()
    centre = np.zeros(2) if base is None else np.asarray(q, dtype=float)[list(base)]
    bodies = robot.kinematics.body_poses(np.asarray(q, dtype=float))
    boxes = [
        shape_box_corners(s) @ bodies[s.link][:3, :3].T + bodies[s.link][:3, 3]
        for s in robot.shapes
    ]
    low = [C for C in boxes if C[:, 2].min() < below]
    if not low:
        return -math.inf, 0.0
    P = np.concatenate(low)
    return float(P[:, 2].max()), float(np.max(np.linalg.norm(P[:, :2] - centre, axis=1)))
