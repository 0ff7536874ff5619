"""The CasADi forward kinematics against pinocchio: poses and Jacobians to 1e-9 (STACK §3a)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from helpers import SHARED_DESIGNS

import planner
from planner.robots import load_fleet
from planner.robots.fk import SymbolicKinematics

TOL = 1e-9


@pytest.fixture(scope="module")
def fleet():
    return load_fleet(planner.load_design(SHARED_DESIGNS / "wall_52"))


def _random_chain(rng: np.random.Generator, n: int) -> pin.Model:
    """A chain of every joint type the symbolic model handles, with random placements."""
    model = pin.Model()
    kinds = [
        lambda: pin.JointModelRX(),
        lambda: pin.JointModelRY(),
        lambda: pin.JointModelRZ(),
        lambda: pin.JointModelPX(),
        lambda: pin.JointModelPY(),
        lambda: pin.JointModelPZ(),
        lambda: pin.JointModelRevoluteUnaligned(_unit(rng)),
        lambda: pin.JointModelPrismaticUnaligned(_unit(rng)),
    ]
    parent = 0
    for i in range(n):
        M = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
        jid = model.addJoint(parent, kinds[int(rng.integers(len(kinds)))](), M, f"j{i}")
        model.appendBodyToJoint(jid, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
        parent = jid
    tip = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
    model.addFrame(pin.Frame("tool", parent, tip, pin.FrameType.OP_FRAME))
    return model


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _check(model: pin.Model, rng: np.random.Generator, n_samples: int) -> None:
    fk = SymbolicKinematics(model)
    q = ca.SX.sym("q", model.nq)
    R, p = fk.frame_pose(q, "tool")
    f = ca.Function("f", [q], [p, R, ca.jacobian(p, q), ca.jacobian(ca.vec(R), q)])
    data = model.createData()
    fid = model.getFrameId("tool")
    for _ in range(n_samples):
        qv = rng.uniform(-3, 3, size=model.nq)
        p_ca, R_ca, Jp_ca, JR_ca = (np.asarray(v) for v in f(qv))
        pin.framesForwardKinematics(model, data, qv)
        M = data.oMf[fid]
        np.testing.assert_allclose(p_ca.ravel(), M.translation, atol=TOL)
        np.testing.assert_allclose(R_ca, M.rotation, atol=TOL)
        J = pin.computeFrameJacobian(model, data, qv, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(Jp_ca, J[:3], atol=TOL)
        # Angular part: dR/dq_i R^T = [ω_i]× for each joint i.
        for i in range(model.nv):
            dR = JR_ca[:, i].reshape(3, 3, order="F")
            W = dR @ M.rotation.T
            np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], J[3:, i], atol=TOL)


def test_fleet_fk_matches_pinocchio(fleet) -> None:
    rng = np.random.default_rng(0)
    for robot in fleet.robots:
        _check(robot.model, rng, 50)


def test_fleet_fk_within_limits_matches_pinocchio(fleet) -> None:
    rng = np.random.default_rng(1)
    for robot in fleet.robots:
        fk = SymbolicKinematics(robot.model).function()
        for _ in range(50):
            qv = rng.uniform(robot.lower, robot.upper)
            p, R = (np.asarray(v) for v in fk(qv))
            T = robot.tool_pose(qv)
            np.testing.assert_allclose(p.ravel(), T[:3, 3], atol=TOL)
            np.testing.assert_allclose(R, T[:3, :3], atol=TOL)


@pytest.mark.parametrize("seed", range(6))
def test_random_chains_match_pinocchio(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    _check(_random_chain(rng, int(rng.integers(2, 9))), rng, 20)


def test_planar_and_continuous_joints_positions() -> None:
    """Joints whose nq differs from nv (cos/sin): poses only, Jacobians are w.r.t. q."""
    rng = np.random.default_rng(7)
    model = pin.Model()
    j0 = model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(j0, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
    M = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
    j1 = model.addJoint(j0, pin.JointModelRUBZ(), M, "wheel")
    model.appendBodyToJoint(j1, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
    model.addFrame(pin.Frame("tool", j1, M, pin.FrameType.OP_FRAME))
    model.lowerPositionLimit[:2] = -3
    model.upperPositionLimit[:2] = 3
    fk = SymbolicKinematics(model).function()
    data = model.createData()
    for _ in range(20):
        qv = pin.randomConfiguration(model)
        p, R = (np.asarray(v) for v in fk(qv))
        pin.framesForwardKinematics(model, data, qv)
        np.testing.assert_allclose(
            p.ravel(), data.oMf[model.getFrameId("tool")].translation, atol=TOL
        )
        np.testing.assert_allclose(R, data.oMf[model.getFrameId("tool")].rotation, atol=TOL)


@pytest.mark.parametrize("seed", range(4))
def test_batched_body_poses_match_pinocchio(seed: int) -> None:
    """``Kinematics.body_poses_many`` (numpy, all states at once) equals pinocchio row by row."""
    from planner.robots._pinocchio import Kinematics

    rng = np.random.default_rng(100 + seed)
    model = _random_chain(rng, 7)
    kin = Kinematics(model)
    Q = rng.uniform(-3, 3, size=(25, model.nq))
    many = kin.body_poses_many(Q)
    for i, q in enumerate(Q):
        np.testing.assert_allclose(many[i], kin.body_poses(q), atol=TOL)


def test_batched_body_poses_of_the_fleet(fleet) -> None:
    rng = np.random.default_rng(7)
    for r in fleet.robots:
        Q = rng.uniform(r.lower, r.upper, size=(30, r.n_dof))
        many = r.kinematics.body_poses_many(Q)
        assert many.shape == (30, r.model.njoints, 4, 4)
        for i, q in enumerate(Q):
            np.testing.assert_allclose(many[i], r.kinematics.body_poses(q), atol=TOL)
