"""Where each robot's tool can go, and which targets no robot can reach (a necessary condition).

Before any NLP of §III-B, a target that lies outside the box the mobile robot's tool can sweep,
or whose centre of mass is outside the crane hook's footprint, can be declared infeasible with a
reason that names it. The box is the exact extreme of each tool coordinate over the joint
limits, found by maximising it with IPOPT from the best of a few hundred sampled configurations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from planner.design import Design
from planner.robots.fk import SymbolicKinematics
from planner.robots.fleet import Fleet, Robot

Array = NDArray[np.float64]

#: Sampled configurations from which the extremes are polished: enough to land in the basin
#: of the global extreme for chains of a few joints.
_SAMPLES = 256


@dataclass(frozen=True)
class Reach:
    """The box the tool of one robot can reach.

    Attributes:
        robot: agent name.
        tool_box: (2, 3) lowest and highest tool position over the joint limits, world frame.
    """

    robot: str
    tool_box: Array

    def contains_box(self, box: Array, tol: float = 1e-6) -> bool:
        """True when the axis-aligned ``box`` (2, 3) meets the tool box."""
        return bool(
            np.all(box[0] <= self.tool_box[1] + tol) and np.all(box[1] >= self.tool_box[0] - tol)
        )


def reach_of(robot: Robot, seed: int = 0) -> Reach:
    """The tool box of a robot (exact extremes per coordinate, by IPOPT)."""
    fk = SymbolicKinematics(robot.model)
    q = ca.SX.sym("q", robot.n_dof)
    _, p = fk.frame_pose(q, "tool")
    rng = np.random.default_rng(seed)
    Q = rng.uniform(robot.lower, robot.upper, size=(_SAMPLES, robot.n_dof))
    P = np.stack([robot.tool_pose(qi)[:3, 3] for qi in Q])
    box = np.stack([P.min(axis=0), P.max(axis=0)])
    opts: dict[str, Any] = {
        "ipopt.print_level": 0,
        "print_time": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": 200,
    }
    for c in range(3):
        for s, row in ((-1.0, 0), (1.0, 1)):
            solver = ca.nlpsol("reach", "ipopt", {"x": q, "f": -s * p[c]}, opts)
            best = int(np.argmax(s * P[:, c]))
            sol = solver(x0=Q[best], lbx=robot.lower, ubx=robot.upper)
            q_opt = np.clip(np.asarray(sol["x"]).ravel(), robot.lower, robot.upper)
            v = float(robot.tool_pose(q_opt)[c, 3])
            box[row, c] = min(box[row, c], v) if s < 0 else max(box[row, c], v)
    return Reach(robot.name, box)


def unreachable(
    fleet: Fleet, design: Design, reaches: dict[str, Reach] | None = None
) -> dict[str, str]:
    """Elements no skeleton can place with this fleet, each with the reason in words.

    Necessary conditions only: the crane's hook must get above the element's centre of mass at
    the stock area and at the target, and the mobile robot's tool must reach the element's
    bounding box at its target. Returns element id → reason (empty when all are reachable).
    """
    reaches = reaches or {r.name: reach_of(r) for r in fleet.robots}
    crane, mobile = reaches[fleet.crane.name], reaches[fleet.mobile.name]
    out: dict[str, str] = {}
    stock = np.asarray(design.site.stock_center, dtype=float)
    for e in design.elements:
        why = []
        com = e.com_world
        for what, xy in (("target", com[:2]), ("stock area", stock[:2])):
            lo, hi = crane.tool_box[0, :2], crane.tool_box[1, :2]
            if np.any(xy < lo - 1e-6) or np.any(xy > hi + 1e-6):
                why.append(
                    f"the {fleet.crane.name}'s hook reaches x {lo[0]:.2f}…{hi[0]:.2f}, "
                    f"y {lo[1]:.2f}…{hi[1]:.2f} m, not the {what} at "
                    f"({xy[0]:.2f}, {xy[1]:.2f})"
                )
        top = float(e.aabb_world[1, 2])
        if top > crane.tool_box[1, 2]:
            why.append(
                f"its top at z {top:.2f} m is above the {fleet.crane.name}'s hook height "
                f"{crane.tool_box[1, 2]:.2f} m"
            )
        if not mobile.contains_box(e.aabb_world):
            lo, hi = e.aabb_world
            tb = mobile.tool_box
            why.append(
                f"its target box x {lo[0]:.2f}…{hi[0]:.2f}, y {lo[1]:.2f}…{hi[1]:.2f}, "
                f"z {lo[2]:.2f}…{hi[2]:.2f} m is outside what the {fleet.mobile.name}'s tool "
                f"reaches (x {tb[0, 0]:.2f}…{tb[1, 0]:.2f}, y {tb[0, 1]:.2f}…{tb[1, 1]:.2f}, "
                f"z {tb[0, 2]:.2f}…{tb[1, 2]:.2f} m)"
            )
        if why:
            out[e.id] = f"element {e.id!r} is out of reach: " + "; ".join(why)
    return out
