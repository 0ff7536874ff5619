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

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from planner.robots.fleet import Fleet, Robot

Array = NDArray[np.float64]

#: Height (m) the lowest point of the hook or its load keeps above the placed elements under
#: the way across.
CLEARANCE = 0.3

#: How far (m) a mobile robot with empty hands backs its base away from its tool before it
#: drives to the next configuration (and comes back in by at the end).
BACK_OFF = 0.6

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
) -> dict[str, Array] | None:
    """agent → (4, n_dof) vertices of a lift-over (and back-off) path from ``q0`` to ``q1``,
    or None when no moving agent needs one (the line passes high enough, nothing to back
    away from).

    Args:
        fleet: the agents.
        q0, q1: agent → (n_dof,) the phase's start and end.
        moving: the agents that move in the phase.
        held: agent → (8, 3) world corners of the box around what it holds at ``q0`` (the
            element hangs rigidly from the hook, so its depth below the tool is constant).
        boxes: (m, 2, 3) bounding boxes of the placed elements.
    """
    out = {a: np.stack([q0[a], q0[a], q1[a], q1[a]]).astype(float) for a in q0}
    detoured: set[str] = set()  # agents given a lift-over or a back-off
    fractions = None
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
        out[a][1, iz] = out[a][2, iz] = z
        detoured.add(a)
        legs = np.array([abs(z - z0), float(np.linalg.norm(t1[:2, 3] - t0[:2, 3])), abs(z - z1)])
        fractions = np.concatenate([[0.0], np.cumsum(legs)]) / max(float(legs.sum()), 1e-9)
        fractions[-1] = 1.0
    for a in moving:
        r = fleet.robot(a)
        base = r.base_joints()
        if a in detoured or lift_joint(r) is not None or base is None or a in held:
            continue
        # A mobile robot with empty hands backs away from where its tool is before it
        # drives, and comes back in at the end: its arm leaves the face it let go of.
        ix, iy = base
        for k, q in ((1, q0[a]), (2, q1[a])):
            tool = r.tool_pose(q)[:2, 3]
            away = np.asarray(q, dtype=float)[[ix, iy]] - tool
            norm = float(np.linalg.norm(away))
            if norm < 1e-6:
                continue
            out[a][k] = np.asarray(q, dtype=float)
            out[a][k, [ix, iy]] += BACK_OFF * away / norm
            out[a][k] = np.clip(out[a][k], r.lower, r.upper)
            detoured.add(a)
    if not detoured:
        return None
    if fractions is None:
        fractions = np.array([0.0, 0.2, 0.8, 1.0])
    # The other agents move straight, in step with the legs of the hoist (or the back-off).
    for a in q0:
        if a in detoured:
            continue
        d = np.asarray(q1[a], dtype=float) - np.asarray(q0[a], dtype=float)
        out[a] = np.asarray(q0[a], dtype=float) + fractions[:, None] * d
    return out
