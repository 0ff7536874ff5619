"""Inverse kinematics for initial guesses: a tool point, approach and orientation, near a reference.

Not a bound: it seeds the NLPs of §III-B (KOMO needs a good initialisation, §IV-E). It
minimises ``|p_tool(q) - p*|² + w_a |R_tool(q) a - a*|² + w_R |R_tool(q) - R*|²
+ Σ_i w_i (q_i - q_ref,i)²`` within the joint limits by damped Gauss–Newton (Levenberg–
Marquardt) steps on pinocchio's kinematics and Jacobians: a few dozen microseconds a step,
where an IPOPT solve of the same problem costs milliseconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.robots.fleet import Robot

Array = NDArray[np.float64]

#: Gauss–Newton steps at most, and the step (∞-norm, m or rad) below which it stops.
_MAX_STEPS = 40
_STEP_TOL = 1e-7


def _skew(v: Array) -> Array:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


@dataclass(eq=False)
class InverseKinematics:
    """The IK of one robot."""

    robot: Robot

    @classmethod
    def of(cls, robot: Robot) -> InverseKinematics:
        """The IK of a robot."""
        return cls(robot)

    def _residual(
        self,
        q: Array,
        target: Array,
        approach: Array | None,
        w_a: float,
        rotation: Array | None,
        w_R: float,
        q_ref: Array,
        sw: Array,
    ) -> tuple[Array, Array]:
        r = self.robot
        T = r.tool_pose(q)
        J = r.kinematics.tool_jacobian(q)
        Jv, Jw = J[:3], J[3:]
        R = T[:3, :3]
        res = [T[:3, 3] - target]
        jac = [Jv]
        if approach is not None and w_a > 0:
            a = R @ r.approach
            res.append(np.sqrt(w_a) * (a - approach))
            jac.append(np.sqrt(w_a) * (-_skew(a) @ Jw))
        if rotation is not None and w_R > 0:
            for k in range(3):
                res.append(np.sqrt(w_R) * (R[:, k] - rotation[:, k]))
                jac.append(np.sqrt(w_R) * (-_skew(R[:, k]) @ Jw))
        res.append(sw * (q - q_ref))
        jac.append(np.diag(sw))
        return np.concatenate(res), np.vstack(jac)

    def solve(
        self,
        target: Array,
        q_ref: Array,
        *,
        approach: Array | None = None,
        approach_weight: float = 0.0,
        rotation: Array | None = None,
        rotation_weight: float = 0.0,
        weights: Array | None = None,
        q0: Array | None = None,
    ) -> Array:
        """(n_dof,) joint values that bring the tool to ``target`` (3,) near ``q_ref``.

        ``approach`` (3,) is the wanted world direction of the tool's approach axis, weighted by
        ``approach_weight``; ``rotation`` (3, 3) the wanted tool orientation, weighted by
        ``rotation_weight``; ``weights`` (n_dof,) pull each joint to ``q_ref`` (default 1e-6:
        a regulariser, not a pull).
        """
        r = self.robot
        w = np.full(r.n_dof, 1e-6) if weights is None else np.asarray(weights, dtype=float)
        sw = np.sqrt(w)
        target = np.asarray(target, dtype=float)
        q_ref = np.asarray(q_ref, dtype=float)
        q = np.clip(q_ref if q0 is None else q0, r.lower, r.upper)
        args = (target, approach, approach_weight, rotation, rotation_weight, q_ref, sw)
        res, jac = self._residual(q, *args)
        cost = float(res @ res)
        damping = 1e-3
        for _ in range(_MAX_STEPS):
            H = jac.T @ jac
            g = jac.T @ res
            step = -np.linalg.solve(H + damping * (np.diag(np.diag(H)) + 1e-9 * np.eye(r.n_dof)), g)
            q_new = np.clip(q + step, r.lower, r.upper)
            res_new, jac_new = self._residual(q_new, *args)
            cost_new = float(res_new @ res_new)
            if cost_new < cost:
                moved = float(np.max(np.abs(q_new - q)))
                q, res, jac, cost = q_new, res_new, jac_new, cost_new
                damping = max(damping / 3, 1e-7)
                if moved < _STEP_TOL:
                    break
            else:
                damping *= 10
                if damping > 1e8:
                    break
        return q
