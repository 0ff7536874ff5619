"""Joint limits, and velocity and acceleration limits where the robot file declares them.

Joint values are checked at every sample (between samples the motion is linear, so it stays
within them). Velocities are the slopes between consecutive samples, accelerations the change
of slope over the mean of the two intervals — the rates a controller following the samples
linearly would have to reach.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from planner.verify.report import VerifyConfig
from planner.verify.robots import VRobot

Array = NDArray[np.float64]
#: add(kind, t, bodies, depth, detail, t_end)
Add = Callable[[str, float, tuple[str, ...], float, str, float], None]


def runs(idx: NDArray[np.int64]) -> list[NDArray[np.int64]]:
    """Sorted indices split into runs of consecutive values."""
    if len(idx) == 0:
        return []
    return list(np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1))


def _unit(robot: VRobot, j: int) -> str:
    return "m" if robot.prismatic[j] else "rad"


def check_positions(robot: VRobot, t: Array, Q: Array, cfg: VerifyConfig, add: Add) -> None:
    """Every sample within the joint limits."""
    over = np.maximum(robot.lower - Q, Q - robot.upper)
    for j, name in enumerate(robot.joints):
        for run in runs(np.flatnonzero(over[:, j] > cfg.limit_tolerance)):
            k = int(run[int(np.argmax(over[run, j]))])
            add(
                "joint_limit",
                float(t[k]),
                (f"{robot.name}.{name}",),
                float(over[k, j]),
                f"{robot.name}.{name} = {Q[k, j]:.4f} {_unit(robot, j)} outside "
                f"[{robot.lower[j]:.4f}, {robot.upper[j]:.4f}]",
                float(t[int(run[-1])]),
            )


def check_rates(robot: VRobot, t: Array, Q: Array, cfg: VerifyConfig, add: Add) -> None:
    """Velocities and accelerations within the declared limits (joints without none skip)."""
    if len(t) < 2:
        return
    dt = np.diff(t)
    dq = np.diff(Q, axis=0)
    moving = dt > 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(moving[:, None], dq / np.where(moving, dt, 1.0)[:, None], 0.0)
    # Two samples at one instant with different values: a jump, infinitely fast.
    jump = ~moving[:, None] & (np.abs(dq) > cfg.continuity_tolerance)
    v = np.where(jump, np.inf, v)
    for j, name in enumerate(robot.joints):
        unit = _unit(robot, j)
        vmax = robot.velocity[j]
        if np.isfinite(vmax):
            over = np.abs(v[:, j]) - vmax * (1 + cfg.rate_tolerance)
            for run in runs(np.flatnonzero(over > 0)):
                k = int(run[int(np.argmax(over[run]))])
                add(
                    "velocity",
                    float(t[k]),
                    (f"{robot.name}.{name}",),
                    float(abs(v[k, j])),
                    f"{robot.name}.{name} moves at {abs(v[k, j]):.3f} {unit}/s, "
                    f"above its limit of {vmax:.3f} {unit}/s",
                    float(t[int(run[-1]) + 1]),
                )
        amax = robot.acceleration[j]
        if np.isfinite(amax) and len(t) > 2:
            mid = (dt[:-1] + dt[1:]) / 2
            ok = (mid > 1e-9) & np.isfinite(v[:-1, j]) & np.isfinite(v[1:, j])
            a = np.where(ok, np.diff(v[:, j]) / np.where(ok, mid, 1.0), 0.0)
            over = np.abs(a) - amax * (1 + cfg.rate_tolerance)
            for run in runs(np.flatnonzero(over > 0)):
                k = int(run[int(np.argmax(over[run]))])
                add(
                    "acceleration",
                    float(t[k + 1]),
                    (f"{robot.name}.{name}",),
                    float(abs(a[k])),
                    f"{robot.name}.{name} accelerates at {abs(a[k]):.3f} {unit}/s², "
                    f"above its limit of {amax:.3f} {unit}/s²",
                    float(t[int(run[-1]) + 1]),
                )


def undeclared(robots: tuple[VRobot, ...]) -> list[str]:
    """Notes on the joints whose velocity or acceleration limit the robot file leaves out."""
    out = []
    for kind in ("velocity", "acceleration"):
        missing = [
            f"{r.name}.{name}"
            for r in robots
            for name, x in zip(r.joints, getattr(r, kind), strict=True)
            if not np.isfinite(x)
        ]
        if missing:
            out.append(f"{kind} limits not declared (not checked): {', '.join(missing)}")
    return out
