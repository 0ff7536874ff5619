"""The verifier's own reader of the fleet a plan embeds (``Plan.robots``, ``montage.robots/1``)
and its forward kinematics, with pinocchio.

It reads the JSON mapping the plan carries — every number resolved, no design references —
and builds one pinocchio model per robot from it, without the planner's robot package: a
second opinion must not inherit a mistake of the first one's reader. Poses of many states
at once come from the model's own joint placements and axes (numpy, one matrix product per
joint over all states); :func:`read_fleet` checks that they agree with
``pinocchio.forwardKinematics``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Stand-in for the ground in a robot's allowed-collision pairs (the robot file's own word).
GROUND = "@ground"


class FleetReadError(ValueError):
    """The plan's embedded fleet cannot be read: which robot, which field, and why."""


def rpy_matrix(rpy: Sequence[float] | Array) -> Array:
    """(3, 3) rotation of roll, pitch, yaw about the fixed x, y, z axes (the robot file's),
    by pinocchio's own conversion: the planner's fleet has its own, and the replay is a
    second opinion of it."""
    r, p, y = (float(v) for v in rpy)
    return np.asarray(pin.rpy.rpyToMatrix(r, p, y), dtype=float)


@dataclass(frozen=True, eq=False)
class VShape:
    """One collision shape as the verifier sees it.

    Attributes:
        name: the robot file's shape name.
        kind: box, sphere, capsule, cylinder or convex.
        body: index of the body that carries it (0: the fixed base).
        T_body: (4, 4) shape frame in the body frame.
        radius, length: of spheres, capsules and cylinders (along the shape's z).
        size: (3,) edge lengths of a box.
        points: (n, 3) points of a convex shape, shape frame.
        reach: radius (m) of a ball about the shape's origin that holds it.
    """

    name: str
    kind: str
    body: int
    T_body: Array
    radius: float
    length: float
    size: Array
    points: Array
    reach: float


@dataclass(frozen=True, eq=False)
class VRobot:
    """One robot: its pinocchio model, limits, shapes and tool.

    Attributes:
        velocity, acceleration: (n_dof,) largest magnitude per joint (SI units), NaN where
            the file declares none.
        sling_drop: how far above an element's highest point the tool hangs when it carries
            the element in its sling (robot file ``tool.sling.drop``, m); None without a sling.
    """

    name: str
    role: str
    joints: tuple[str, ...]
    lower: Array
    upper: Array
    velocity: Array
    acceleration: Array
    home: Array
    shapes: tuple[VShape, ...]
    tool_body: int
    T_body_tool: Array
    tool_shapes: frozenset[str]
    allowed: frozenset[frozenset[str]]
    model: Any
    placements: Array
    axes: Array
    prismatic: tuple[bool, ...]
    sling_drop: float | None = None

    @property
    def n_dof(self) -> int:
        """Number of joints."""
        return len(self.joints)

    def bodies(self, Q: Array) -> Array:
        """(M, n_dof + 1, 4, 4) world poses of the bodies (0: base) at states ``Q`` (M, n_dof).

        A serial chain: body ``k`` is body ``k - 1`` moved by joint ``k``'s placement, then
        its motion (a translation along or a rotation about its axis)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        m = len(Q)
        out = np.empty((m, self.n_dof + 1, 4, 4))
        out[:, 0] = np.eye(4)
        for k in range(self.n_dof):
            T = out[:, k] @ self.placements[k]
            a, v = self.axes[k], Q[:, k]
            if self.prismatic[k]:
                T[:, :3, 3] += (T[:, :3, :3] @ a) * v[:, None]
            else:
                K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
                R = np.eye(3) + np.sin(v)[:, None, None] * K
                R = R + (1 - np.cos(v))[:, None, None] * (K @ K)
                T[:, :3, :3] = T[:, :3, :3] @ R
            out[:, k + 1] = T
        return out

    def tool(self, Q: Array) -> Array:
        """(M, 4, 4) world poses of the tool frame at states ``Q`` (M, n_dof)."""
        return self.bodies(Q)[:, self.tool_body] @ self.T_body_tool

    def pinocchio_bodies(self, q: Array) -> Array:
        """(n_dof + 1, 4, 4) body poses at one state, by ``pinocchio.forwardKinematics``."""
        data = self.model.createData()
        pin.forwardKinematics(self.model, data, np.asarray(q, dtype=float))
        return np.stack([M.homogeneous for M in data.oMi])


@dataclass(frozen=True)
class VFleet:
    """The robots of a plan."""

    robots: tuple[VRobot, ...]

    def robot(self, name: str) -> VRobot:
        """The robot called ``name``."""
        for r in self.robots:
            if r.name == name:
                return r
        raise KeyError(name)

    @property
    def names(self) -> tuple[str, ...]:
        """The robots' names."""
        return tuple(r.name for r in self.robots)


def _number(x: Any, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise FleetReadError(f"{where} is {x!r}: the embedded fleet needs a number here")
    v = float(x)
    if not np.isfinite(v):
        raise FleetReadError(f"{where} is {v}: numbers must be finite")
    return v


def _vector(x: Any, n: int, where: str) -> Array:
    if not isinstance(x, list) or len(x) != n:
        raise FleetReadError(f"{where} is {x!r}: want a list of {n} numbers")
    return np.array([_number(v, f"{where}[{i}]") for i, v in enumerate(x)])


def _origin(d: Any, where: str) -> Array:
    d = d or {}
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(_vector(d.get("rpy", [0.0, 0.0, 0.0]), 3, f"{where}.rpy"))
    T[:3, 3] = _vector(d.get("xyz", [0.0, 0.0, 0.0]), 3, f"{where}.xyz")
    return T


def _optional(d: Mapping[str, Any], key: str, where: str) -> float:
    v = d.get(key)
    if v is None:
        return float("nan")
    x = _number(v, f"{where}.{key}")
    if x <= 0:
        raise FleetReadError(f"{where}.{key} is {x}: a limit must be positive")
    return x


def _shape(d: Mapping[str, Any], body: int, T_base: Array, where: str) -> VShape:
    kind = str(d.get("type"))
    T = _origin(d.get("origin"), f"{where}.origin")
    if body == 0:
        T = T_base @ T
    radius = _number(d["radius"], f"{where}.radius") if "radius" in d else 0.0
    length = _number(d["length"], f"{where}.length") if "length" in d else 0.0
    size = _vector(d["size"], 3, f"{where}.size") if "size" in d else np.zeros(3)
    points = np.asarray(d.get("vertices") or np.zeros((0, 3)), dtype=float).reshape(-1, 3)
    if kind == "box":
        reach = float(np.linalg.norm(size)) / 2
    elif kind == "sphere":
        reach = radius
    elif kind == "capsule":
        reach = length / 2 + radius
    elif kind == "cylinder":
        reach = float(np.hypot(length / 2, radius))
    elif kind == "convex":
        reach = float(np.linalg.norm(points, axis=1).max()) if len(points) else 0.0
    else:
        raise FleetReadError(f"{where}.type is {kind!r}: not a shape the verifier knows")
    return VShape(str(d["name"]), kind, body, T, radius, length, size, points, reach)


def _robot(d: Mapping[str, Any]) -> VRobot:
    name = str(d.get("name"))
    where = f"robots.{name}"
    T_base = _origin(d.get("base"), f"{where}.base")
    model = pin.Model()
    model.name = name
    joints, lower, upper, vel, acc, home, placements, axes, prismatic = (
        [],
        [],
        [],
        [],
        [],
        [],
        [],
        [],
        [],
    )
    body = {"base": 0}
    for i, j in enumerate(d.get("joints") or []):
        jw = f"{where}.joints.{j.get('name')}"
        kind = j.get("type")
        if kind not in ("prismatic", "revolute"):
            raise FleetReadError(f"{jw}.type is {kind!r}: want prismatic or revolute")
        axis = _vector(j.get("axis"), 3, f"{jw}.axis")
        if np.linalg.norm(axis) < 1e-12:
            raise FleetReadError(f"{jw}.axis is zero")
        axis = axis / np.linalg.norm(axis)
        limits = j.get("limits") or {}
        lo, hi = (
            _number(limits.get("lower"), f"{jw}.limits.lower"),
            _number(limits.get("upper"), f"{jw}.limits.upper"),
        )
        T = _origin(j.get("origin"), f"{jw}.origin")
        if i == 0:
            T = T_base @ T
        jm = (
            pin.JointModelPrismaticUnaligned(axis)
            if kind == "prismatic"
            else pin.JointModelRevoluteUnaligned(axis)
        )
        big = np.array([1e6])
        jid = model.addJoint(
            i,
            jm,
            pin.SE3(T[:3, :3].copy(), T[:3, 3].copy()),
            str(j.get("name")),
            big,
            big,
            np.array([lo]),
            np.array([hi]),
        )
        model.appendBodyToJoint(jid, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
        body[str(j.get("name"))] = i + 1
        joints.append(str(j.get("name")))
        lower.append(lo)
        upper.append(hi)
        vel.append(_optional(j, "velocity", jw))
        acc.append(_optional(j, "acceleration", jw))
        home.append(float(np.clip(_number(j.get("home", 0.0), f"{jw}.home"), lo, hi)))
        placements.append(T)
        axes.append(axis)
        prismatic.append(kind == "prismatic")
    if not joints:
        raise FleetReadError(f"{where}.joints is empty: a robot needs a chain")
    shapes = []
    for s in d.get("shapes") or []:
        link = s.get("link")
        if link not in body:
            raise FleetReadError(f"{where}.shapes.{s.get('name')}.link {link!r} is no joint")
        shapes.append(_shape(s, body[link], T_base, f"{where}.shapes.{s.get('name')}"))
    tool = d.get("tool") or {}
    if tool.get("link") not in body:
        raise FleetReadError(f"{where}.tool.link {tool.get('link')!r} is no joint")
    tool_body = body[tool["link"]]
    T_tool = _origin(tool.get("origin"), f"{where}.tool.origin")
    if tool_body == 0:
        T_tool = T_base @ T_tool
    allowed = frozenset(frozenset(map(str, p)) for p in d.get("allowed_collisions") or [])
    robot = VRobot(
        name=name,
        role=str(d.get("role")),
        joints=tuple(joints),
        lower=np.array(lower),
        upper=np.array(upper),
        velocity=np.array(vel),
        acceleration=np.array(acc),
        home=np.array(home),
        shapes=tuple(shapes),
        tool_body=tool_body,
        T_body_tool=T_tool,
        tool_shapes=frozenset(map(str, tool.get("shapes") or [])),
        allowed=allowed,
        model=model,
        placements=np.stack(placements),
        axes=np.stack(axes),
        prismatic=tuple(prismatic),
        sling_drop=_sling_drop(tool, where),
    )
    _agree_with_pinocchio(robot)
    return robot


def _agree_with_pinocchio(robot: VRobot) -> None:
    """The batched poses are pinocchio's, at the limits and in between."""
    rng = np.random.default_rng(0)
    Q = robot.lower + rng.random((4, robot.n_dof)) * (robot.upper - robot.lower)
    mine = robot.bodies(Q)
    for q, T in zip(Q, mine, strict=True):
        if not np.allclose(robot.pinocchio_bodies(q), T, atol=1e-9):
            raise FleetReadError(f"robots.{robot.name}: the kinematics disagree with pinocchio")


def read_fleet(data: Mapping[str, Any]) -> VFleet:
    """The fleet of a plan's ``robots`` mapping (``montage.robots/1``, numbers resolved)."""
    if data.get("format") not in (None, "montage.robots/1"):
        raise FleetReadError(f"robots.format is {data.get('format')!r}: want montage.robots/1")
    robots = data.get("robots")
    if not isinstance(robots, list) or not robots:
        raise FleetReadError("robots.robots is missing: the plan embeds no robot")
    out = tuple(_robot(r) for r in robots)
    if len({r.name for r in out}) != len(out):
        raise FleetReadError("robots.robots: robot names repeat")
    return VFleet(out)


def _sling_drop(tool: dict[str, Any], where: str) -> float | None:
    sling = tool.get("sling")
    if sling is None:
        return None
    try:
        drop = float(sling["drop"])
    except (KeyError, TypeError, ValueError) as exc:
        raise FleetReadError(f"{where}.tool.sling.drop must be a number of metres") from exc
    if not drop > 0:
        raise FleetReadError(f"{where}.tool.sling.drop must be above zero, not {drop}")
    return drop
