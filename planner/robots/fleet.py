"""Robots and fleets as values: a robot file resolved against a design (paper §V-B).

:func:`load_fleet` reads a robot file (YAML or JSON, :mod:`planner.robots.schema`), resolves
every :class:`~planner.robots.schema.DesignRef` with the design's extent, and builds each robot's
pinocchio model. A :class:`Robot` carries numpy data (limits, home, shapes, tool) plus the
pinocchio model that the adapters (:mod:`planner.scene`, :mod:`planner.nlp`) use.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pinocchio as pin
import yaml
from numpy.typing import NDArray
from pydantic import ValidationError

from planner.design import Design
from planner.errors import DesignError
from planner.geometry import transform
from planner.meshes import shape_geometry
from planner.robots._pinocchio import JointDef, Kinematics, build_model
from planner.robots.extent import DesignExtent
from planner.robots.limits import JointLimits, joint_limits
from planner.robots.schema import DesignRef, FleetSpec, OriginSpec, RobotSpec, Scalar
from planner.robots.shapes import Shape

Array = NDArray[np.float64]
Role = Literal["crane", "mobile"]

#: The id of the ground in allowed-collision pairs of a robot file.
GROUND_NAME = "@ground"


class RobotFileError(DesignError):
    """A robot file that does not parse, breaks the schema, or does not fit the design."""

    code = "robots-invalid"


def _rpy(rpy: list[float]) -> Array:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


@dataclass(frozen=True, eq=False)
class Robot:
    """One agent, resolved for a design.

    Attributes:
        name: agent name.
        role: ``crane`` or ``mobile``.
        joint_names: (n_dof,) joint names, root first.
        joint_kinds: (n_dof,) ``prismatic`` or ``revolute``.
        axes: (n_dof, 3) unit joint axes, each in its joint's frame.
        lower, upper: (n_dof,) joint limits (m or rad).
        home: (n_dof,) home configuration.
        weights: (n_dof,) weights of each joint's motion in the path cost.
        shapes: collision shapes.
        tool_link: body index that carries the tool.
        T_link_tool: (4, 4) tool frame in that body's frame.
        approach: (3,) unit direction in the tool frame in which the tool pushes into an element.
        tool_shapes: names of the shapes that belong to the tool (may touch the held element).
        allowed: pairs of shape names (or with ``@ground``) exempt from collision checks.
        model: the pinocchio model (used by the adapters only).
        limits: each joint's largest speed and acceleration, and lifting power.
        travel: (n_dof,) the posture for driving with empty hands (robot file ``travel``),
            NaN for the joints that have none.
        sling_drop: the lifting sling's drop (robot file ``tool.sling``, m), None without one.
    """

    name: str
    role: Role
    joint_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    axes: Array
    lower: Array
    upper: Array
    home: Array
    weights: Array
    shapes: tuple[Shape, ...]
    tool_link: int
    T_link_tool: Array
    approach: Array
    tool_shapes: frozenset[str]
    allowed: frozenset[frozenset[str]]
    model: pin.Model
    limits: JointLimits
    travel: Array | None = None
    sling_drop: float | None = None

    def travel_posture(self, q: Array) -> Array | None:
        """``q`` with the joints that have a travel value set to it (within the limits), or
        None when the robot file gives none."""
        if self.travel is None or not np.any(np.isfinite(self.travel)):
            return None
        out = np.where(np.isfinite(self.travel), self.travel, np.asarray(q, dtype=float))
        return np.clip(out, self.lower, self.upper)

    @property
    def n_dof(self) -> int:
        """Number of joints (= nq = nv for the joint types of a robot file)."""
        return len(self.joint_names)

    @cached_property
    def kinematics(self) -> Kinematics:
        """Numeric forward kinematics (pinocchio); not thread-safe."""
        return Kinematics(self.model)

    def tool_pose(self, q: Array) -> Array:
        """(4, 4) world pose of the tool at ``q`` (n_dof,)."""
        return self.kinematics.tool_pose(q)

    def shape_poses(self, q: Array) -> Array:
        """(n_shapes, 4, 4) world poses of the collision shapes at ``q`` (n_dof,)."""
        bodies = self.kinematics.body_poses(q)
        return np.stack([bodies[s.link] @ s.T_link_shape for s in self.shapes])

    def base_joints(self) -> tuple[int, int] | None:
        """Indices of the joints that translate the robot's base along world x and y.

        They are the leading prismatic joints of the chain whose axes are x and y (the first
        joint's frame is the base placement); None when the chain does not start that way.
        """
        ix = iy = None
        for i, a in enumerate(self.leading_prismatic_axes()):
            if abs(a[0]) > 1 - 1e-9:
                ix = i
            elif abs(a[1]) > 1 - 1e-9:
                iy = i
        return None if ix is None or iy is None else (ix, iy)

    def leading_prismatic_axes(self) -> list[Array]:
        """World directions (3,) of the leading prismatic joints of the chain, root first
        (the first joint's frame is the base placement); they stop at the first revolute."""
        out = []
        R = np.eye(3)
        for i, (kind, axis) in enumerate(zip(self.joint_kinds, self.axes, strict=True)):
            if kind != "prismatic":
                break
            R = R @ np.asarray(self.model.jointPlacements[i + 1].rotation)
            out.append(R @ axis)
        return out

    def geometry_model(self) -> pin.GeometryModel:
        """The robot's shapes as a pinocchio GeometryModel (coal geometries on its joints)."""
        gm = pin.GeometryModel()
        for s in self.shapes:
            M = pin.SE3(s.T_link_shape[:3, :3].copy(), s.T_link_shape[:3, 3].copy())
            gm.addGeometryObject(pin.GeometryObject(s.name, s.link, M, shape_geometry(s)))
        return gm

    def within_limits(self, q: Array, tol: float = 1e-6) -> bool:
        """True when every joint of ``q`` (n_dof,) is inside its limits (± tol)."""
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def limit_violations(self, q: Array, tol: float = 1e-6) -> list[str]:
        """Words for each joint of ``q`` (n_dof,) outside its limits."""
        out = []
        for name, v, lo, hi in zip(self.joint_names, q, self.lower, self.upper, strict=True):
            if v < lo - tol or v > hi + tol:
                out.append(f"{self.name}.{name} = {v:.4f} outside [{lo:.4f}, {hi:.4f}]")
        return out


@dataclass(frozen=True, eq=False)
class Fleet:
    """The agents that build one design.

    Attributes:
        name: fleet name from the robot file.
        robots: the agents, in file order.
        extent: the design lengths the file was resolved with.
        spec: the robot file as validated (for plans that replay without the project).
    """

    name: str
    robots: tuple[Robot, ...]
    extent: DesignExtent
    spec: FleetSpec

    @property
    def crane(self) -> Robot:
        """The agent with role ``crane``."""
        return next(r for r in self.robots if r.role == "crane")

    @property
    def mobile(self) -> Robot:
        """The agent with role ``mobile``."""
        return next(r for r in self.robots if r.role == "mobile")

    def robot(self, name: str) -> Robot:
        """The agent with this name (KeyError when there is none)."""
        for r in self.robots:
            if r.name == name:
                return r
        raise KeyError(name)

    @property
    def assumed(self) -> tuple[str, ...]:
        """What was assumed for this fleet (the file's own list, then each joint limit taken
        from the defaults of its type), in words."""
        return tuple(self.spec.assumed) + tuple(a for r in self.robots for a in r.limits.assumed)

    def home(self) -> dict[str, Array]:
        """Home configuration of every agent, by name."""
        return {r.name: r.home.copy() for r in self.robots}


class _Resolver:
    def __init__(self, extent: DesignExtent, robot: str) -> None:
        self.values = extent.as_dict()
        self.robot = robot

    def __call__(self, v: Scalar, what: str) -> float:
        if isinstance(v, DesignRef):
            return v.times * self.values[v.ref] + v.plus
        return float(v)

    def origin(self, o: OriginSpec, what: str) -> Array:
        xyz = np.array([self(c, f"{what}.xyz") for c in o.xyz])
        return transform(_rpy(list(o.rpy)), xyz)


def _robot(spec: RobotSpec, extent: DesignExtent) -> Robot:
    res = _Resolver(extent, spec.name)
    body = {"base": 0} | {j.name: i + 1 for i, j in enumerate(spec.joints)}
    T_base = res.origin(spec.base, "base")
    joints = []
    for i, j in enumerate(spec.joints):
        lo = res(j.limits.lower, f"{j.name}.limits.lower")
        hi = res(j.limits.upper, f"{j.name}.limits.upper")
        if not lo < hi:
            raise RobotFileError(
                f"robot {spec.name!r}: joint {j.name!r} has lower limit {lo:.4f} not below "
                f"upper {hi:.4f} for this design",
                field=f"robots.{spec.name}.joints.{j.name}.limits",
            )
        axis = np.asarray(j.axis, dtype=float)
        T = res.origin(j.origin, j.name)
        joints.append(
            JointDef(
                j.name, j.type, axis / np.linalg.norm(axis), T_base @ T if i == 0 else T, lo, hi
            )
        )
    home = np.array([res(j.home, f"{j.name}.home") for j in spec.joints])
    lower = np.array([j.lower for j in joints])
    upper = np.array([j.upper for j in joints])
    home = np.clip(home, lower, upper)
    travel = np.array(
        [np.nan if j.travel is None else res(j.travel, f"{j.name}.travel") for j in spec.joints]
    )
    shapes = []
    for s in spec.shapes:
        if s.type == "box":
            assert s.size is not None
            dims = np.array([res(c, f"{s.name}.size") for c in s.size])
        elif s.type == "sphere":
            assert s.radius is not None
            dims = np.array([res(s.radius, f"{s.name}.radius"), 0.0, 0.0])
        elif s.type == "convex":
            assert s.vertices is not None
            points = np.asarray(s.vertices, dtype=float)
            dims = np.ptp(points, axis=0)
        else:
            assert s.radius is not None and s.length is not None
            dims = np.array([res(s.radius, s.name), res(s.length, s.name), 0.0])
        used = {"box": 3, "sphere": 1, "convex": 0}.get(s.type, 2)
        if np.any(dims[:used] <= 0) or (
            s.type == "convex" and np.linalg.matrix_rank(points - points.mean(axis=0)) < 3
        ):
            raise RobotFileError(
                f"robot {spec.name!r}: shape {s.name!r} has a non-positive size for this design",
                field=f"robots.{spec.name}.shapes.{s.name}",
            )
        T_link = res.origin(s.origin, s.name)
        if body[s.link] == 0:
            T_link = T_base @ T_link
        pts = np.asarray(s.vertices, dtype=float) if s.type == "convex" else np.zeros((0, 3))
        shapes.append(Shape(s.name, s.type, body[s.link], T_link, dims, pts))
    T_tool = res.origin(spec.tool.origin, "tool")
    tool_link = body[spec.tool.link]
    if tool_link == 0:
        T_tool = T_base @ T_tool
    approach = np.asarray(spec.tool.approach, dtype=float)
    model = build_model(spec.name, joints, T_tool, tool_link)
    return Robot(
        name=spec.name,
        role=spec.role,
        joint_names=tuple(j.name for j in joints),
        joint_kinds=tuple(j.kind for j in joints),
        axes=np.stack([j.axis for j in joints]),
        lower=lower,
        upper=upper,
        home=home,
        weights=np.array([j.weight for j in spec.joints]),
        shapes=tuple(shapes),
        tool_link=tool_link,
        T_link_tool=T_tool,
        approach=approach / np.linalg.norm(approach),
        tool_shapes=frozenset(spec.tool.shapes),
        allowed=frozenset(frozenset(p) for p in spec.allowed_collisions),
        model=model,
        limits=joint_limits(spec),
        travel=travel,
        sling_drop=None if spec.tool.sling is None else float(spec.tool.sling.drop),
    )


def parse_fleet(data: str | bytes | dict[str, Any], *, name: str = "robot file") -> FleetSpec:
    """Validate a robot file's content (YAML or JSON text, or a parsed mapping)."""
    doc: Any = data
    if isinstance(data, bytes | str):
        try:
            doc = yaml.safe_load(data)
        except yaml.YAMLError as exc:
            raise RobotFileError(f"{name} is not valid YAML/JSON ({exc})", field=name) from exc
    try:
        return FleetSpec.model_validate(doc)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"])
        raise RobotFileError(f"{err['msg']}", field=f"{name}: {loc}" if loc else name) from exc


def default_fleet_spec() -> FleetSpec:
    """The default fleet shipped with the planner (``default_fleet.yaml``)."""
    text = resources.files("planner.robots").joinpath("default_fleet.yaml").read_text("utf-8")
    return parse_fleet(text, name="default_fleet.yaml")


def resolve_fleet(spec: FleetSpec, design: Design) -> Fleet:
    """Resolve a validated robot file for a design: sizes, limits, pinocchio models."""
    extent = DesignExtent.of(design)
    return Fleet(spec.name, tuple(_robot(r, extent) for r in spec.robots), extent, spec)


def load_fleet(design: Design, source: str | Path | FleetSpec | None = None) -> Fleet:
    """The fleet for a design: from a robot file path, a validated spec, or the default."""
    if source is None:
        spec = default_fleet_spec()
    elif isinstance(source, FleetSpec):
        spec = source
    else:
        path = Path(source)
        try:
            text = path.read_text("utf-8")
        except OSError as exc:
            raise RobotFileError(f"cannot read the robot file ({exc})", field=str(path)) from exc
        spec = parse_fleet(json.loads(text) if path.suffix == ".json" else text, name=path.name)
    return resolve_fleet(spec, design)
