"""The robot file (``montage.robots/1``): pydantic models of a fleet, the edge of the robots.

A robot file describes the agents of paper §V-B (Fig. 2) as data: each robot is a serial chain
of prismatic and revolute joints with limits, collision shapes attached to the chain's bodies,
a tool frame (the point that touches an element, Table I ``touch``) and a home configuration.
Its *role* says which actions of the skeleton (eq. 3) it performs: a ``crane`` picks at the
stock area, lifts and hands over; a ``mobile`` robot takes over and places.

Any number in the file may instead be a :class:`DesignRef`, ``{ref: top_z, times: 1, plus: 2}``,
a length read from the design it is used for (its bounds, the stock area, the ground): that is
how the default fleet is sized to reach every target and the stock area of whatever design it
builds. The refs are listed in :data:`REFS` and computed in :mod:`planner.robots.extent`.
Conventions: metres, radians, z up, ``rpy`` is roll–pitch–yaw about fixed x, y, z.
"""

from __future__ import annotations

import math
from typing import Annotated, Final, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

FORMAT_ID: Final = "montage.robots/1"

#: The lengths a robot file may refer to, each read from the design (see ``extent.py``).
REFS: dict[str, str] = {
    "x_min": "lowest x of the design's elements and the stock area",
    "x_max": "highest x of the design's elements and the stock area",
    "y_min": "lowest y of the design's elements and the stock area",
    "y_max": "highest y of the design's elements and the stock area",
    "center_x": "x of the middle of the design and stock area's bounds",
    "center_y": "y of the middle of the design and stock area's bounds",
    "ground_z": "height of the ground",
    "top_z": "height of the design's highest point",
    "height": "top_z - ground_z",
    "element_height": "the largest vertical extent of one element at its target pose",
    "element_size": "the largest extent of one element along any axis",
    "clear_z": "top_z + element_height: an element above this clears every placed one",
    "stock_x": "x of the stock area's centre",
    "stock_y": "y of the stock area's centre",
    "stock_z": "height of the stock area's floor",
    "span": "the larger horizontal extent of the design and stock area's bounds",
}

RefName = Literal[
    "x_min",
    "x_max",
    "y_min",
    "y_max",
    "center_x",
    "center_y",
    "ground_z",
    "top_z",
    "height",
    "element_height",
    "element_size",
    "clear_z",
    "stock_x",
    "stock_y",
    "stock_z",
    "span",
]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class DesignRef(_Model):
    """A number taken from the design: ``times * <ref> + plus``."""

    ref: RefName = Field(description="Which length of the design (see REFS).")
    times: float = Field(default=1.0, description="Factor applied to the design's length.")
    plus: float = Field(default=0.0, description="Offset added after the factor (m).")


Scalar = float | DesignRef
Vec3 = Annotated[list[Scalar], Field(min_length=3, max_length=3)]
Axis = Annotated[list[float], Field(min_length=3, max_length=3)]


def _finite(v: float, what: str) -> float:
    if not math.isfinite(v):
        raise ValueError(f"{what} is {v}; numbers must be finite")
    return v


class OriginSpec(_Model):
    """A placement relative to the parent frame: translation, then fixed-axis roll–pitch–yaw."""

    xyz: Vec3 = Field(default=[0.0, 0.0, 0.0], description="Translation (m).")
    rpy: Annotated[list[float], Field(min_length=3, max_length=3)] = Field(
        default=[0.0, 0.0, 0.0], description="Roll, pitch, yaw about the parent's x, y, z (rad)."
    )


class LimitsSpec(_Model):
    """Joint range: metres for prismatic joints, radians for revolute ones."""

    lower: Scalar = Field(description="Lowest joint value.")
    upper: Scalar = Field(description="Highest joint value.")


class JointSpec(_Model):
    """One joint of the chain; it moves the body that follows it."""

    name: str = Field(min_length=1, description="Unique name within the robot.")
    type: Literal["prismatic", "revolute"] = Field(description="Joint type.")
    axis: Axis = Field(description="Motion axis in the joint frame (normalised at load).")
    origin: OriginSpec = Field(
        default_factory=OriginSpec, description="Joint frame relative to the previous joint's."
    )
    limits: LimitsSpec = Field(description="Range of the joint.")
    home: Scalar = Field(default=0.0, description="Value in the home configuration.")
    travel: Scalar | None = Field(
        default=None,
        description="Value while the robot drives with empty hands between two tasks: a "
        "compact, low posture (arm folded, lift down) that passes under and between placed "
        "elements; the joints without one move straight. Used for the start of a path, which "
        "the path bounds then optimise.",
    )
    weight: float = Field(
        default=1.0, gt=0, description="Weight of this joint's motion in the path cost f_path."
    )
    velocity: float | None = Field(
        default=None,
        gt=0,
        description="Largest speed of the joint (m/s or rad/s); when absent, the default of "
        "its type (planner.robots.limits), listed among the fleet's assumptions.",
    )
    acceleration: float | None = Field(
        default=None,
        gt=0,
        description="Largest acceleration of the joint (m/s² or rad/s²); when absent, the "
        "default of its type, listed among the fleet's assumptions.",
    )
    power: float | None = Field(
        default=None,
        gt=0,
        description="Lifting power (W) of a hoist or lift: carrying an element of mass m, the "
        "joint moves no faster than power / (m g). Absent: the load does not slow it.",
    )

    @field_validator("axis")
    @classmethod
    def _axis_nonzero(cls, v: list[float]) -> list[float]:
        for i, c in enumerate(v):
            _finite(c, f"axis[{i}]")
        if math.sqrt(sum(c * c for c in v)) < 1e-9:
            raise ValueError("axis is zero; a joint needs a direction")
        return v


class ShapeSpec(_Model):
    """A collision shape attached to a body of the chain.

    ``box``: ``size`` (x, y, z); ``sphere``: ``radius``; ``capsule`` and ``cylinder``:
    ``radius`` and ``length`` along the shape's z axis, centred at its origin; ``convex``:
    ``vertices``, points in the shape frame whose convex hull is the shape.
    """

    name: str = Field(min_length=1, description="Unique name within the robot.")
    link: str = Field(
        description="Name of the joint whose body carries the shape, or 'base' for the fixed root."
    )
    type: Literal["box", "sphere", "capsule", "cylinder", "convex"] = Field(
        description="Shape type."
    )
    size: Vec3 | None = Field(default=None, description="Box edge lengths (m).")
    radius: Scalar | None = Field(default=None, description="Sphere, capsule or cylinder radius.")
    length: Scalar | None = Field(default=None, description="Capsule or cylinder length (m).")
    vertices: list[Annotated[list[float], Field(min_length=3, max_length=3)]] | None = Field(
        default=None, description="Points of a convex shape (m); at least four, not coplanar."
    )
    origin: OriginSpec = Field(default_factory=OriginSpec, description="Shape frame in the body.")

    @model_validator(mode="after")
    def _dimensions(self) -> ShapeSpec:
        if self.type == "box" and self.size is None:
            raise ValueError(f"shape {self.name!r}: a box needs 'size'")
        if self.type in ("sphere", "capsule", "cylinder") and self.radius is None:
            raise ValueError(f"shape {self.name!r}: a {self.type} needs 'radius'")
        if self.type in ("capsule", "cylinder") and self.length is None:
            raise ValueError(f"shape {self.name!r}: a {self.type} needs 'length'")
        if self.type == "convex" and (self.vertices is None or len(self.vertices) < 4):
            raise ValueError(f"shape {self.name!r}: a convex shape needs at least 4 'vertices'")
        return self


class SlingSpec(_Model):
    """A lifting sling the crane hangs an element from when its hook meets none of the
    element's faces squarely (a voussoir stored tilted as it is built): the hook plumb above
    the element's centre of mass, ``drop`` above its highest point, the slings' legs wrapped
    round the element below it."""

    drop: float = Field(
        gt=0.0, le=10.0, description="Height (m) of the hook's lowest point above the element."
    )


class ToolSpec(_Model):
    """The tool-centre point: the point of the robot that touches the element it grasps."""

    link: str = Field(description="Name of the joint whose body carries the tool.")
    origin: OriginSpec = Field(default_factory=OriginSpec, description="Tool frame in the body.")
    approach: Axis = Field(
        default=[0.0, 0.0, 1.0],
        description="Direction in the tool frame in which the tool pushes into what it touches.",
    )
    shapes: list[str] = Field(
        default_factory=list,
        description="Shapes of the tool itself: they may touch the grasped element.",
    )
    sling: SlingSpec | None = Field(
        default=None,
        description="The crane's lifting sling, for elements none of whose faces the hook meets "
        "squarely; without one such an element cannot be picked.",
    )


class RobotSpec(_Model):
    """One agent: a serial chain with collision shapes and a tool."""

    name: str = Field(min_length=1, description="Unique name of the agent in the fleet.")
    role: Literal["crane", "mobile"] = Field(
        description="crane: pick at the stock, liftUp, hand over; mobile: take over and place."
    )
    base: OriginSpec = Field(
        default_factory=OriginSpec, description="Where the chain's root stands in the world."
    )
    joints: list[JointSpec] = Field(min_length=1, description="The chain, root first.")
    shapes: list[ShapeSpec] = Field(min_length=1, description="Collision geometry.")
    tool: ToolSpec = Field(description="The tool-centre point.")
    allowed_collisions: list[Annotated[list[str], Field(min_length=2, max_length=2)]] = Field(
        default_factory=list,
        description=(
            "Pairs of shape names that may touch (adjacent bodies); '@ground' stands for the "
            "ground, so ['base', '@ground'] lets a base stand on it."
        ),
    )

    @model_validator(mode="after")
    def _names(self) -> RobotSpec:
        joints = [j.name for j in self.joints]
        if len(set(joints)) != len(joints):
            raise ValueError(f"robot {self.name!r}: joint names repeat")
        shapes = [s.name for s in self.shapes]
        if len(set(shapes)) != len(shapes):
            raise ValueError(f"robot {self.name!r}: shape names repeat")
        links = {"base", *joints}
        for s in self.shapes:
            if s.link not in links:
                raise ValueError(
                    f"robot {self.name!r}: shape {s.name!r} on unknown link {s.link!r}"
                )
        if self.tool.link not in links:
            raise ValueError(f"robot {self.name!r}: tool on unknown link {self.tool.link!r}")
        for name in self.tool.shapes:
            if name not in shapes:
                raise ValueError(f"robot {self.name!r}: tool shape {name!r} does not exist")
        for pair in self.allowed_collisions:
            for name in pair:
                if name != "@ground" and name not in shapes:
                    raise ValueError(
                        f"robot {self.name!r}: allowed collision names unknown shape {name!r}"
                    )
        return self


class FleetSpec(_Model):
    """A robot file: the agents that build a design."""

    format: Literal["montage.robots/1"] = Field(
        default="montage.robots/1", description="Format id."
    )
    name: str = Field(default="fleet", description="Name of the fleet.")
    description: str = Field(default="", description="Free text.")
    robots: list[RobotSpec] = Field(min_length=1, description="The agents.")
    assumed: list[str] = Field(
        default_factory=list,
        description="What Montage assumed for this fleet (joint speeds and accelerations the "
        "file did not give), in words; written into the fleet a plan embeds.",
    )

    @model_validator(mode="after")
    def _roles(self) -> FleetSpec:
        names = [r.name for r in self.robots]
        if len(set(names)) != len(names):
            raise ValueError("robot names repeat")
        roles = [r.role for r in self.robots]
        for role in ("crane", "mobile"):
            if roles.count(role) != 1:
                raise ValueError(
                    f"a fleet needs exactly one robot with role {role!r} (has {roles.count(role)})"
                )
        return self


def fleet_json_schema() -> dict[str, object]:
    """The JSON Schema of a robot file (published next to the design schema)."""
    return FleetSpec.model_json_schema()
