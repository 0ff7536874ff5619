"""The plan's clock: each phase's path timed under the robots' speed and acceleration limits.

Every time in a plan comes from here: the sample times of the trajectories, hence each action's
start and end, each step's duration, the construction-time estimate, and the report, CSV and
glTF that read them. The geometric path is never changed: only its samples get times.

A phase's path is the waypoints of both robots (agent → (m, n_dof)), found by P_full, P_RRT or
the straight line. :func:`time_path` gives them times so that the robots start and end the
phase at rest (they grasp, hand over and release standing still) and no joint passes its
``velocity`` or ``acceleration`` (:mod:`planner.robots.limits`), time-optimally along the path.

**Library.** toppra (TOPP-RA, Pham & Pham, IEEE T-RO 2018) computes the time-optimal
parametrisation of a *fixed geometric path* of many waypoints under joint velocity and
acceleration bounds, which is exactly this problem. ruckig was the alternative: it generates
jerk-limited point-to-point motions online, and would leave the path between waypoints (or
stop at every one), so it does not fit a re-timing of paths that were collision-checked as
they are. toppra interpolates the waypoints with a cubic spline in a path parameter s, here
the time each segment takes at full speed, and solves on a grid that contains every waypoint.

**Guard.** toppra meets the bounds at its grid points; the plan stores the waypoints and a
replay reads their finite differences. So after toppra the times are checked at the samples
themselves, and stretched uniformly (speeds scale by 1/k, accelerations by 1/k²) until every
segment speed |Δq|/Δt, every change of speed between segments over the mean of their Δt, and
the first and last segment's 2|Δq|/Δt² (starting or stopping at rest) is within the limits. By
the mean value theorem these finite differences are averages of the spline's own speeds and
accelerations, so the stretch is small; it makes the sampled check exact.

**Load.** Carrying an element of mass m, a joint with a lifting ``power`` (the crane's hoist)
moves no faster than power / (m g) (:meth:`planner.robots.limits.JointLimits.
velocity_carrying`); the hook's and the gripper's own masses are left out. Accelerations do not
depend on the load: the default limits are already those of a swinging, loaded crane.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from planner.robots.fleet import Fleet

Array = NDArray[np.float64]

#: s: the shortest phase. Grasping, handing over and releasing take time even without motion.
MIN_PHASE = 2.0

#: s: a segment that takes less than this at full speed is standing still (a repeated sample).
_STILL = 1e-6

#: Grid points of toppra's solve per phase, besides the waypoints themselves.
_GRID = 100


def limits_of(fleet: Fleet, agents: list[str], carried: Mapping[str, float]) -> tuple[Array, Array]:
    """(D,) velocity and acceleration limits of the agents' joints stacked in that order, each
    agent carrying ``carried[agent]`` kg (0 when absent)."""
    v = [fleet.robot(a).limits.velocity_carrying(carried.get(a, 0.0)) for a in agents]
    acc = [fleet.robot(a).limits.acceleration for a in agents]
    return np.concatenate(v), np.concatenate(acc)


def distinct_samples(q: Mapping[str, Array], fleet: Fleet) -> NDArray[np.bool_]:
    """(m,) mask of the samples of a phase path to keep: a sample where no joint of any agent
    has moved since the last kept one is dropped, unless the whole phase stands still (a
    repeated sample would take no time, and a finite difference over it is undefined)."""
    agents = [r.name for r in fleet.robots if r.name in q]
    Q = np.concatenate([np.asarray(q[a], dtype=float) for a in agents], axis=1)
    v_max, _ = limits_of(fleet, agents, {})
    keep = np.ones(len(Q), dtype=bool)
    last = 0
    for i in range(1, len(Q)):
        if np.max(np.abs(Q[i] - Q[last]) / v_max) > _STILL:
            last = i
        else:
            keep[i] = False
    if not keep[1:].any():
        return np.ones(len(Q), dtype=bool)
    if not keep[-1]:
        # The phase ends exactly at its switching configuration: keep the last sample instead.
        keep[last] = False
        keep[-1] = True
    return keep


def time_path(
    q: Mapping[str, Array],
    fleet: Fleet,
    carried: Mapping[str, float] | None = None,
    *,
    min_duration: float = MIN_PHASE,
) -> Array:
    """(m,) times from 0 of one phase's m samples, at rest at both ends, within the limits.

    Args:
        q: agent → (m, n_dof) joint values along the phase, the same m for every agent.
        fleet: the robots, with their joint limits.
        carried: agent → mass (kg) of the element it holds during the phase.
        min_duration: the phase lasts at least this long (s); a shorter one is slowed evenly.
    """
    agents = [r.name for r in fleet.robots if r.name in q]
    Q = np.concatenate([np.asarray(q[a], dtype=float) for a in agents], axis=1)
    v_max, a_max = limits_of(fleet, agents, carried or {})
    m = len(Q)
    if m < 2:
        return np.zeros(m)
    ds = np.max(np.abs(np.diff(Q, axis=0)) / v_max, axis=1)
    moving = ds > _STILL
    if not moving.any():
        return np.linspace(0.0, min_duration, m)
    if not moving.all():
        raise ValueError(
            "a phase path repeats a sample inside a motion; drop repeated samples before timing"
        )
    s = np.concatenate([[0.0], np.cumsum(ds)])
    t = _toppra_times(s, Q, v_max, a_max)
    k = max(1.0, stretch_needed(t, Q, v_max, a_max), min_duration / t[-1])
    return t * k


def stretch_needed(t: Array, Q: Array, v_max: Array, a_max: Array) -> float:
    """The factor k ≥ 0 by which the sample times ``t`` (m,) of ``Q`` (m, D), at rest at both
    ends, must grow for every finite difference to be within the limits (≤ 1: they are)."""
    dt = np.diff(t)
    dq = np.diff(Q, axis=0)
    v = dq / dt[:, None]
    ratio_v = float(np.max(np.abs(v) / v_max))
    # Starting and stopping at rest: a segment of Δt covers at most a Δt²/2.
    ends = np.stack([dq[0] / dt[0] ** 2, dq[-1] / dt[-1] ** 2]) * 2
    ratio_a = float(np.max(np.abs(ends) / a_max))
    if len(dt) > 1:
        acc = np.diff(v, axis=0) / ((dt[:-1] + dt[1:]) / 2)[:, None]
        ratio_a = max(ratio_a, float(np.max(np.abs(acc) / a_max)))
    return max(ratio_v, float(np.sqrt(ratio_a)))


def _toppra_times(s: Array, Q: Array, v_max: Array, a_max: Array) -> Array:
    """(m,) times at the path parameters ``s`` (m,) of the time-optimal rest-to-rest motion
    along the spline through ``Q`` (m, D), by toppra; when toppra finds no parametrisation, each
    segment's time at full speed (the guard of :func:`time_path` then slows it enough)."""
    # Imported here: toppra loads matplotlib (1.7 s), which importing the planner (the CLI, the
    # service's pages) should not pay for.
    import toppra
    import toppra.algorithm
    import toppra.constraint

    path = toppra.SplineInterpolator(s, Q)
    grid = np.unique(np.concatenate([s, np.linspace(0.0, s[-1], _GRID + 1)]))
    constraints = [
        toppra.constraint.JointVelocityConstraint(np.stack([-v_max, v_max], axis=1)),
        toppra.constraint.JointAccelerationConstraint(np.stack([-a_max, a_max], axis=1)),
    ]
    algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=grid, solver_wrapper="seidel")
    _, sd_vec, _ = algo.compute_parameterization(0.0, 0.0)
    if sd_vec is None or not np.all(np.isfinite(sd_vec)):
        # s is each segment's time at full speed: the guard then slows it to within the limits.
        return s.copy()
    sd = np.asarray(sd_vec, dtype=float)
    gaps = np.diff(grid)
    speeds = sd[:-1] + sd[1:]
    # Constant path acceleration between grid points: Δt = 2 Δs / (ṡ_k + ṡ_k+1).
    dt = np.where(speeds > 0, 2 * gaps / np.where(speeds > 0, speeds, 1.0), np.inf)
    if not np.all(np.isfinite(dt)):
        return s.copy()
    t_grid = np.concatenate([[0.0], np.cumsum(dt)])
    return np.asarray(t_grid[np.searchsorted(grid, s)], dtype=float)
