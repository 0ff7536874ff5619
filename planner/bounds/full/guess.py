"""P_full's initial guesses of a phase path (paper §IV-F: P_full initialised with P_seq's
switching configurations, and with an RRT path for the final smoothing).

Owns the rest-to-rest time law (:func:`rest_profile`), the straight line between the phase's two
switching configurations (:func:`straight_path`) — the unconstrained minimiser of the squared
accelerations —, the crane's lift-over path (:func:`_detour`, from :mod:`planner.bounds.detour`),
the resampling of a given path to the NLP's waypoints (:func:`resample`, :func:`resample_legs`)
and the metric that measures joint motion in metres (:func:`joint_scale`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from planner.bounds.detour import detour_vertices
from planner.bounds.full.cache import PathCache
from planner.bounds.full.check import PathChecker
from planner.bounds.full.phases import Phase
from planner.meshes import shape_box_corners
from planner.problem import BoundProblem
from planner.robots.fleet import Fleet

Array = NDArray[np.float64]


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
