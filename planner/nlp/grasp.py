"""Where the crane takes an element at the stock: on a face its hook meets squarely, or by its
lifting sling (paper §III-B, Table I ``touch``; issue 24).

A tool may touch the element it holds but not go into it. The touch rows of P_seq
(:func:`planner.nlp.construction.touch_clear_rows`) keep every tool capsule on the outer side
of the plane it touches, within the grasp tolerance; since the element lies wholly on the
inner side of each of its hull's planes, that bounds the tool's penetration into the element
itself, for as long as the grasp lasts. A hook of radius r whose axis is tilted by θ from the
face's normal goes r(1 − cos θ) behind that plane, so it can meet only faces within
``acos(1 − tol / r)`` of its axis, and its axis tilts no further than its joints let it.

This module chooses, for the crane's pick, a face the hook can meet that way above the
element's centre of mass (the hook hangs it level), and where there is none (a voussoir of an
arch stored in the orientation it is built in) the robot file's sling: the hook plumb above
the centre of mass, ``drop`` above the element's highest point, the element hanging below it.
Which it is decides the touch's plane parameter; the NLP is the same.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.nlp.instance import ElementData
from planner.robots.fleet import Robot

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CraneHold:
    """How the crane holds an element from the pick on.

    Attributes:
        face: index of the hull plane the hook touches, or -1 for the sling.
        square: the hook meets that face squarely (False: the flattest face of an element
            with none it can, for a crane without a sling; its pick cannot succeed).
        plane: (4,) the touched plane in the element frame, ``n·x = d`` (n outward): the
            face's, or for the sling the level plane ``drop`` above the element's top at
            the stock.
        why: words for the choice (the sling's: why no face would do).
    """

    face: int
    plane: Array
    why: str
    square: bool = True

    @property
    def sling(self) -> bool:
        """The element hangs from the sling."""
        return self.face < 0


def tool_tilt(robot: Robot) -> float:
    """Largest angle (rad) between the tool's approach axis and straight down that the
    robot's revolute joints reach (their limits' corners; a turn about the vertical adds
    none)."""
    revolute = [i for i, k in enumerate(robot.joint_kinds) if k == "revolute"]
    q0 = np.clip(np.zeros(robot.n_dof), robot.lower, robot.upper)
    best = 0.0
    for corner in itertools.product((0, 1), repeat=len(revolute)):
        q = q0.copy()
        for i, c in zip(revolute, corner, strict=True):
            q[i] = robot.upper[i] if c else robot.lower[i]
        a = robot.tool_pose(q)[:3, :3] @ robot.approach
        best = max(best, math.acos(float(np.clip(-a[2], -1.0, 1.0))))
    return best


def square_angle(robot: Robot, tolerance: float) -> float:
    """Largest angle (rad) between a face's inward normal and the tool's approach axis at
    which every tool capsule stays within ``tolerance`` of the face's plane."""
    tools = [s for s in robot.shapes if s.name in robot.tool_shapes]
    radii = [float(r) for s in tools for r in s.covering_capsules()[1]]
    r = min(radii, default=0.0)
    return math.pi / 2 if r <= tolerance else math.acos(1.0 - tolerance / r)


def crane_hold(
    d: ElementData, crane: Robot, tolerance: float, min_width: float, sling_drop: float | None
) -> CraneHold:
    """The crane's hold on element ``d`` at its stock pose (see the module's docstring)."""
    R, p = d.T_stock[:3, :3], d.T_stock[:3, 3]
    up_local = R.T @ np.array([0.0, 0.0, 1.0])
    reach = tool_tilt(crane) + square_angle(crane, tolerance)
    n, off = d.planes[:, :3], d.planes[:, 3]
    real = np.linalg.norm(n, axis=1) > 0.5
    best, best_s = -1, -math.inf
    for i in map(int, np.flatnonzero(real & (d.widths >= min_width))):
        cos_up = float(n[i] @ up_local)
        if cos_up < math.cos(reach):
            continue
        # Where the vertical through the centre of mass crosses the face's plane: on the face.
        s = (off[i] - n[i] @ d.com) / cos_up
        x = d.com + s * up_local
        if np.all(n[real] @ x - off[real] <= 1e-6) and s > best_s:
            best, best_s = i, s
    if best >= 0:
        return CraneHold(best, d.planes[best].copy(), "")
    steepest = math.degrees(math.acos(float(np.clip(np.max(n[real] @ up_local), -1, 1))))
    why = (
        f"no face of it looks up within {math.degrees(reach):.0f}° (the flattest is "
        f"{steepest:.0f}° from level), so the hook cannot meet one squarely"
    )
    if sling_drop is None:
        # The flattest face: the NLP's rows keep the hook out of it, so the pick fails, and
        # says why.
        i = int(np.argmax(np.where(real, n @ up_local, -np.inf)))
        return CraneHold(i, d.planes[i].copy(), why + " and the crane has no sling", False)
    top = float(np.max((R @ d.vertices)[2]) + p[2])
    # The level plane drop above the top, in the element frame: up_local·x = z − p_z.
    plane = np.append(up_local, top + sling_drop - p[2])
    return CraneHold(-1, plane, why)
