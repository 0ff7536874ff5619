"""Sampling a trajectory finely enough to check it: linear interpolation between samples and
the probe points whose motion bounds the step between two checked states.

The path bounds' exact check (:mod:`planner.bounds.full`) checks states spaced so that no point
of any robot shape or held element moves more than a given chord between two of them
(:func:`densify`); the points that bound every other point's motion are the corners of each
shape's box (:func:`robot_points`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from planner.meshes import shape_box_corners
from planner.robots.fleet import Fleet

Array = NDArray[np.float64]


def densify(
    t: Array,
    q: Mapping[str, Array],
    points: Callable[[float, Mapping[str, Array]], Array],
    max_step: float,
) -> tuple[Array, dict[str, Array]]:
    """Insert states so that no probe point moves more than ``max_step`` between two of them.

    Args:
        t: (n,) increasing sample times.
        q: agent → (n, n_dof) joint values at those times (interpolated linearly between).
        points: maps a time and its state (agent → (n_dof,)) to probe points (P, 3), world
            frame; P must not change with time.
        max_step: largest chord (m) of any probe point between two returned states.

    Returns:
        (m,) times and agent → (m, n_dof) joint values, the original samples included.
    """
    names = list(q)
    t = np.asarray(t, dtype=float)

    def probe(times: Array) -> Array:
        Q = {a: interpolate(times, t, q[a]) for a in names}
        return np.stack(
            [points(float(x), {a: Q[a][i] for a in names}) for i, x in enumerate(times)]
        )

    P = probe(t)
    ts: list[Array] = []
    for i in range(len(t) - 1):
        d = float(np.max(np.linalg.norm(P[i + 1] - P[i], axis=1))) if P.shape[1] else 0.0
        m = max(1, math.ceil(d / max_step))
        ts.append(t[i] + (t[i + 1] - t[i]) * np.arange(m) / m)
    ts.append(t[-1:])
    t_out = np.concatenate(ts)
    # A rotation's arc is longer than its chord: split where a sub-step still moves too far.
    for _ in range(8):
        P = probe(t_out)
        far = np.max(np.linalg.norm(np.diff(P, axis=0), axis=2), axis=1) > max_step
        if not far.any():
            break
        mids = (t_out[:-1][far] + t_out[1:][far]) / 2
        t_out = np.sort(np.concatenate([t_out, mids]))
    return t_out, {a: interpolate(t_out, t, q[a]) for a in names}


def interpolate(t_new: Array, t: Array, q: Array) -> Array:
    """(m, n_dof) joint values at ``t_new`` (m,), linear between samples t (n,), q (n, n_dof)."""
    return np.stack([np.interp(t_new, t, q[:, j]) for j in range(q.shape[1])], axis=1)


def robot_points(fleet: Fleet) -> Callable[[Mapping[str, Array]], Array]:
    """Probe points of a fleet's shapes: state (agent → (n_dof,)) → (P, 3) world points.

    The corners of each shape's box: the largest chord of any point of a rigid body between two
    poses is reached at a corner of a box around it (the chord is convex in the point).
    """
    corners = {r.name: [(s.link, shape_box_corners(s)) for s in r.shapes] for r in fleet.robots}

    def points(state: Mapping[str, Array]) -> Array:
        out = []
        for r in fleet.robots:
            if r.name not in state:
                continue
            bodies = r.kinematics.body_poses(state[r.name])
            for link, c in corners[r.name]:
                T = bodies[link]
                out.append(c @ T[:3, :3].T + T[:3, 3])
        return np.concatenate(out) if out else np.zeros((0, 3))

    return points
