"""Adapter: symbolic forward kinematics in CasADi, built generically from a pinocchio model.

STACK.md §3(a): walk the model's joints root first, compose each joint placement with the
joint's motion, and read frames from their parent joint and placement. The expressions are
CasADi ``SX`` (or ``MX``) and feed the NLPs of §III-B (P_pose, P_seq) with exact derivatives.
Handled joint models: R{X,Y,Z}, RevoluteUnaligned, RUB{X,Y,Z} (cos/sin), P{X,Y,Z},
PrismaticUnaligned and Planar (x, y, cos, sin).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

Array = NDArray[np.float64]
#: A rigid transform as a (rotation (3, 3), translation (3, 1)) pair of CasADi expressions.
Pose = tuple[Any, Any]


@dataclass(frozen=True)
class _Joint:
    kind: str  # "R", "P", "RUB", "PLANAR"
    axis: Array
    idx_q: int
    parent: int
    R_placement: Array
    p_placement: Array


def _axis_of(shortname: str, joint: Any) -> Array:
    letter = shortname[-1]
    if letter in "XYZ" and not shortname.endswith("Unaligned"):
        e = np.zeros(3)
        e["XYZ".index(letter)] = 1.0
        return e
    return np.asarray(joint.extract().axis, dtype=float)


def _rodrigues(axis: Array, c: Any, s: Any) -> Any:
    K = ca.DM([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return ca.DM.eye(3) + s * K + (1 - c) * (K @ K)


class SymbolicKinematics:
    """CasADi forward kinematics of a pinocchio model (serial or tree)."""

    def __init__(self, model: pin.Model) -> None:
        """Read the joint types, axes, parents and placements of ``model`` once."""
        self.nq = int(model.nq)
        self.nv = int(model.nv)
        joints = []
        for i in range(1, model.njoints):
            jm = model.joints[i]
            name = jm.shortname()
            M = model.jointPlacements[i]
            if name.startswith("JointModelRUB"):
                kind = "RUB"
            elif name == "JointModelPlanar":
                kind = "PLANAR"
            elif name.startswith("JointModelR"):
                kind = "R"
            elif name.startswith("JointModelP"):
                kind = "P"
            else:
                raise NotImplementedError(f"joint type {name} has no symbolic model")
            axis = np.zeros(3) if kind == "PLANAR" else _axis_of(name, jm)
            joints.append(
                _Joint(
                    kind,
                    axis,
                    int(model.idx_qs[i]),
                    int(model.parents[i]),
                    np.asarray(M.rotation),
                    np.asarray(M.translation).reshape(3, 1),
                )
            )
        self._joints = tuple(joints)
        self._frames = {
            f.name: (int(f.parentJoint), np.asarray(f.placement.homogeneous)) for f in model.frames
        }

    def body_poses(self, q: Any) -> list[Pose]:
        """World poses of bodies 0 … n_joints (0 = universe) as (R, p) expressions of q (nq,)."""
        poses: list[Pose] = [(ca.DM.eye(3), ca.DM.zeros(3, 1))]
        for j in self._joints:
            R_par, p_par = poses[j.parent]
            R0 = R_par @ ca.DM(j.R_placement)
            p0 = p_par + R_par @ ca.DM(j.p_placement)
            if j.kind == "R":
                R = R0 @ _rodrigues(j.axis, ca.cos(q[j.idx_q]), ca.sin(q[j.idx_q]))
                p = p0
            elif j.kind == "RUB":
                R = R0 @ _rodrigues(j.axis, q[j.idx_q], q[j.idx_q + 1])
                p = p0
            elif j.kind == "P":
                R = R0
                p = p0 + R0 @ (ca.DM(j.axis.reshape(3, 1)) * q[j.idx_q])
            else:
                c, s = q[j.idx_q + 2], q[j.idx_q + 3]
                Rz = ca.vertcat(
                    ca.horzcat(c, -s, 0.0), ca.horzcat(s, c, 0.0), ca.horzcat(0.0, 0.0, 1.0)
                )
                R = R0 @ Rz
                p = p0 + R0 @ ca.vertcat(q[j.idx_q], q[j.idx_q + 1], 0.0)
            poses.append((R, p))
        return poses

    def frame_pose(self, q: Any, frame: str, poses: list[Pose] | None = None) -> Pose:
        """World pose (R, p) of a named pinocchio frame; reuse ``poses`` from body_poses."""
        parent, T = self._frames[frame]
        R_j, p_j = poses[parent] if poses is not None else self.body_poses(q)[parent]
        return R_j @ ca.DM(T[:3, :3]), p_j + R_j @ ca.DM(T[:3, 3].reshape(3, 1))

    def function(self, frame: str = "tool") -> ca.Function:
        """``fk(q) -> (p (3,), R (3, 3))`` of a frame, as a CasADi Function of SX."""
        q = ca.SX.sym("q", self.nq)
        R, p = self.frame_pose(q, frame)
        return ca.Function(f"fk_{frame}", [q], [p, R], ["q"], ["p", "R"])
