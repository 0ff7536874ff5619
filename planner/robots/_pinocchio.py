"""Adapter: a resolved robot chain as a pinocchio model (paper §V-B, Fig. 2).

Only this module and :mod:`planner.robots.fk` touch pinocchio. Prismatic and revolute joints
along a coordinate axis become ``JointModelP{X,Y,Z}`` / ``JointModelR{X,Y,Z}``, any other axis
the ``…Unaligned`` models; the chain's root is fixed in the world by the base placement.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

Array = NDArray[np.float64]

_AXES = {0: "X", 1: "Y", 2: "Z"}


@dataclass(frozen=True)
class JointDef:
    """A joint of a resolved chain.

    Attributes:
        name: joint name.
        kind: ``prismatic`` or ``revolute``.
        axis: (3,) unit axis in the joint frame.
        T_parent_joint: (4, 4) joint frame in the previous joint's frame (the first joint's
            in the world, base placement included).
        lower, upper: limits.
    """

    name: str
    kind: str
    axis: Array
    T_parent_joint: Array
    lower: float
    upper: float


def _joint_model(kind: str, axis: Array) -> pin.JointModel:
    for i, letter in _AXES.items():
        e = np.zeros(3)
        e[i] = 1.0
        if np.allclose(axis, e, atol=1e-12):
            return getattr(pin, f"JointModel{'P' if kind == 'prismatic' else 'R'}{letter}")()
    if kind == "prismatic":
        return pin.JointModelPrismaticUnaligned(np.asarray(axis, dtype=float))
    return pin.JointModelRevoluteUnaligned(np.asarray(axis, dtype=float))


def build_model(
    name: str, joints: Sequence[JointDef], T_link_tool: Array, tool_link: int
) -> pin.Model:
    """A pinocchio model of a serial chain with a ``tool`` frame (operational frame).

    Body ``i`` (1-based) is the body moved by joint ``i-1``; body 0 is the universe, to which
    the base's shapes are attached.
    """
    model = pin.Model()
    model.name = name
    parent = 0
    big = np.array([1e6])
    for j in joints:
        placement = pin.SE3(j.T_parent_joint[:3, :3].copy(), j.T_parent_joint[:3, 3].copy())
        jid = model.addJoint(
            parent,
            _joint_model(j.kind, j.axis),
            placement,
            j.name,
            big,
            big,
            np.array([j.lower]),
            np.array([j.upper]),
        )
        # The planner is kinematic (§V-C, no dynamics): a unit point mass keeps pinocchio's
        # algorithms well defined without pretending to know the robot's inertia.
        model.appendBodyToJoint(jid, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
        parent = jid
    tool = pin.SE3(T_link_tool[:3, :3].copy(), T_link_tool[:3, 3].copy())
    model.addFrame(pin.Frame("tool", tool_link, tool, pin.FrameType.OP_FRAME))
    return model


class Kinematics:
    """Numeric forward kinematics of one robot with pinocchio (a reusable workspace).

    Not thread-safe: it owns one ``pin.Data``; make one per thread.
    """

    def __init__(self, model: pin.Model) -> None:
        """Wrap a model; allocates its data."""
        self.model = model
        self.data = model.createData()
        self.tool_frame = model.getFrameId("tool")
        self._chain = _chain_of(model)

    def body_poses(self, q: Array) -> Array:
        """(n_bodies, 4, 4) world poses of the bodies (0 = base) at ``q`` (n_dof,)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return np.stack([M.homogeneous for M in self.data.oMi])

    def body_poses_many(self, Q: Array) -> Array:
        """(M, n_bodies, 4, 4) world poses of the bodies at M configurations ``Q`` (M, n_dof).

        The same as :meth:`body_poses` row by row, computed for all rows at once with numpy
        (a validity check of a whole motion; pinocchio's loop would cost a call per state).
        """
        Q = np.asarray(Q, dtype=float)
        m = len(Q)
        out = np.empty((m, len(self._chain) + 1, 4, 4))
        out[:, 0] = np.eye(4)
        for k, (parent, placement, kind, axis, iq, K, K2) in enumerate(self._chain, start=1):
            T = out[:, k]
            np.matmul(out[:, parent], placement, out=T)
            v = Q[:, iq]
            if kind == "prismatic":
                T[:, :3, 3] += (T[:, :3, :3] @ axis) * v[:, None]
            else:  # Rodrigues: R = I + sin v K + (1 - cos v) K²
                R = np.sin(v)[:, None, None] * K + (1 - np.cos(v))[:, None, None] * K2
                R += np.eye(3)
                T[:, :3, :3] = T[:, :3, :3] @ R
        return out

    def tool_pose(self, q: Array) -> Array:
        """(4, 4) world pose of the tool frame at ``q`` (n_dof,)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return np.asarray(self.data.oMf[self.tool_frame].homogeneous)

    def tool_jacobian(self, q: Array) -> Array:
        """(6, n_dof) tool Jacobian, rows (v; ω), in LOCAL_WORLD_ALIGNED."""
        pin.computeJointJacobians(self.model, self.data, np.asarray(q, dtype=float))
        pin.updateFramePlacements(self.model, self.data)
        return np.asarray(
            pin.getFrameJacobian(
                self.model, self.data, self.tool_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            )
        )

    def point_jacobian(self, q: Array, link: int, point_link: Array) -> Array:
        """(3, n_dof) Jacobian of a point fixed in body ``link`` (given in that body's frame)."""
        q = np.asarray(q, dtype=float)
        pin.computeJointJacobians(self.model, self.data, q)
        if link == 0:
            return np.zeros((3, self.model.nv))
        J = pin.getJointJacobian(
            self.model, self.data, link, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        M = self.data.oMi[link]
        r = M.rotation @ np.asarray(point_link, dtype=float)
        # Velocity of the point = v_origin + ω × r, with r from the joint origin in world axes.
        return np.asarray(J[:3] - _skew(r) @ J[3:])


def _chain_of(model: pin.Model) -> tuple[tuple[int, Array, str, Array, int, Array, Array], ...]:
    """Per joint: parent body, (4, 4) placement, ``prismatic``/``revolute``, (3,) axis, q index,
    and the axis's cross-product matrix K and K² (3, 3)."""
    out = []
    for i in range(1, model.njoints):
        jm = model.joints[i]
        name = jm.shortname()
        if name in ("JointModelPrismaticUnaligned", "JointModelRevoluteUnaligned"):
            axis = np.asarray(jm.extract().axis, dtype=float)
        elif name[-1] in "XYZ" and name[:-1] in ("JointModelP", "JointModelR"):
            axis = np.eye(3)[{"X": 0, "Y": 1, "Z": 2}[name[-1]]]
        else:
            raise NotImplementedError(f"joint type {name} has no batched model")
        kind = "prismatic" if name.startswith("JointModelP") else "revolute"
        placement = np.asarray(model.jointPlacements[i].homogeneous, dtype=float)
        K = _skew(axis)
        out.append((int(model.parents[i]), placement, kind, axis, int(model.idx_qs[i]), K, K @ K))
    return tuple(out)


def _skew(v: Array) -> Array:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
