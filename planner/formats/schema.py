"""The `montage.design/1` file format: pydantic models of `design.json`.

These models are the edge of the planner: they validate what a user uploads and
are turned into the frozen dataclasses of :mod:`planner.design` by the loaders.
Their JSON Schema is published by ``montage schema design`` and by the API.

Conventions: lengths in the file's ``units``, converted to metres at load; the
file's ``up_axis`` is turned to +Z at load; quaternions are ``wxyz``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

FORMAT_ID = "montage.design/1"

Units = Literal["m", "cm", "mm", "in", "ft"]
UpAxis = Literal["z", "y"]
JointModel = Literal["dry", "connected"]


def _finite(values: list[float], what: str) -> list[float]:
    for i, v in enumerate(values):
        if not math.isfinite(v):
            raise ValueError(f"{what}[{i}] is {v}; coordinates must be finite numbers")
    return values


Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec2 = Annotated[list[float], Field(min_length=2, max_length=2)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PoseSpec(_Model):
    """Target pose of an element: where its local frame ends up in the world."""

    position: Vec3 = Field(
        description="Origin of the element frame in world coordinates (file units)."
    )
    quaternion_wxyz: Annotated[list[float], Field(min_length=4, max_length=4)] = Field(
        default=[1.0, 0.0, 0.0, 0.0],
        description="Orientation of the element frame, unit quaternion w, x, y, z (normalised).",
    )

    @field_validator("position")
    @classmethod
    def _position_finite(cls, v: list[float]) -> list[float]:
        return _finite(v, "position")

    @field_validator("quaternion_wxyz")
    @classmethod
    def _quaternion_nonzero(cls, v: list[float]) -> list[float]:
        _finite(v, "quaternion_wxyz")
        norm = math.sqrt(sum(c * c for c in v))
        if norm < 1e-9:
            raise ValueError("quaternion_wxyz is zero; a rotation needs a non-zero quaternion")
        return v


class ElementSpec(_Model):
    """One building element: a mesh and the pose it must end in."""

    id: str = Field(min_length=1, max_length=200, description="Unique id of the element.")
    name: str | None = Field(default=None, description="Human-readable name (defaults to the id).")
    mesh: str = Field(
        min_length=1, description="Path of the mesh file inside the bundle (OBJ, STL, PLY or GLB)."
    )
    pose: PoseSpec | None = Field(
        default=None,
        description=(
            "Target pose. When left out, the mesh is in world coordinates and a local frame is "
            "derived: origin at the volume centroid, axes along the principal axes."
        ),
    )
    mass: float | None = Field(default=None, gt=0, description="Mass in kg; overrides density.")
    density: float | None = Field(default=None, gt=0, description="Density in kg/m³.")
    material: str | None = Field(
        default=None, description="Material name; picks the default density when none is given."
    )
    support: bool = Field(
        default=False,
        description="True when the element is a foundation or stands on the ground from the start.",
    )

    @field_validator("mass", "density")
    @classmethod
    def _finite_scalar(cls, v: float | None) -> float | None:
        if v is not None and not math.isfinite(v):
            raise ValueError("must be a finite number")
        return v


class StockAreaSpec(_Model):
    """Where elements are delivered, one at a time, for the crane to pick up."""

    center: Vec3 = Field(description="Centre of the stock area's floor (file units).")
    size: Vec2 = Field(description="Extent along x and y (file units).")


class KeepOutSpec(_Model):
    """An axis-aligned box no robot and no element may enter."""

    name: str = Field(default="keep-out", description="Label shown in the review.")
    min: Vec3 = Field(description="Lower corner (file units).")
    max: Vec3 = Field(description="Upper corner (file units).")

    @model_validator(mode="after")
    def _ordered(self) -> KeepOutSpec:
        if any(lo >= hi for lo, hi in zip(self.min, self.max, strict=True)):
            raise ValueError("min must be below max on every axis")
        return self


class SiteSpec(_Model):
    """The construction site around the design."""

    ground_z: float | None = Field(
        default=None,
        description=(
            "Height of the ground (file units, along the up axis). When left out, the ground is "
            "taken at the design's lowest point and a warning says so."
        ),
    )
    stock_area: StockAreaSpec | None = Field(
        default=None,
        description="Where elements are picked up; when left out, placed beside the design.",
    )
    keep_out: list[KeepOutSpec] = Field(default_factory=list, description="Zones to stay out of.")
    radius: float | None = Field(
        default=None,
        gt=0,
        description=(
            "Radius of the site around the design's centre (file units); an element outside is "
            "an error. Defaults to a generous multiple of the design's size."
        ),
    )


class JointSpec(_Model):
    """A declared connection between two elements."""

    a: str = Field(description="Id of the first element.")
    b: str = Field(description="Id of the second element.")
    type: str = Field(default="joint", description="Kind of joint, free text (e.g. XLapJoint).")
    model: JointModel | None = Field(
        default=None, description="Joint model for the statics; defaults to the design's."
    )


class StructureSpec(_Model):
    """How the statics treat the contacts between elements (paper §IV-C)."""

    joint_model: JointModel = Field(
        default="dry",
        description=(
            "dry: compression and friction only (masonry, stacked blocks); connected: interfaces "
            "carry tension and moment (bolted or glued segments)."
        ),
    )
    friction: float = Field(default=0.6, gt=0, le=2.0, description="Friction coefficient μ.")


class RobotsSpec(_Model):
    """Which fleet builds the design."""

    file: str | None = Field(default=None, description="Robot file inside the bundle.")
    overrides: dict[str, Any] = Field(
        default_factory=dict, description="Values that override the robot file's."
    )


class DesignSpec(_Model):
    """`design.json` of a `montage.design/1` bundle."""

    format: Literal["montage.design/1"] = Field(
        default="montage.design/1", description="Format id."
    )
    name: str = Field(default="design", min_length=1, max_length=200, description="Design name.")
    units: Units = Field(default="m", description="Length unit of every coordinate in the bundle.")
    up_axis: UpAxis = Field(default="z", description="Axis that points up in the files.")
    material: str = Field(default="timber", description="Default material of the elements.")
    density: float | None = Field(
        default=None, gt=0, description="Default density in kg/m³ (overrides the material's)."
    )
    structure: StructureSpec = Field(default_factory=StructureSpec)
    overlaps: Literal["error", "joints"] = Field(
        default="error",
        description=(
            "What an interpenetration between two elements means: an error, or a joint whose "
            "joinery (lap, notch) is not modelled in the meshes."
        ),
    )
    site: SiteSpec = Field(default_factory=SiteSpec)
    robots: RobotsSpec = Field(default_factory=RobotsSpec)
    elements: list[ElementSpec] = Field(min_length=1, description="The elements to build.")
    joints: list[JointSpec] = Field(
        default_factory=list,
        description="Declared joints: their elements may overlap where joinery is not modelled.",
    )
    metadata: dict[str, Any] = Field(
        default_factory=dict, description="Free-form information (source, licence, author)."
    )


def design_json_schema() -> dict[str, Any]:
    """The JSON Schema of `design.json`, as published by ``montage schema design``."""
    schema = DesignSpec.model_json_schema()
    schema["$id"] = "https://montage.invalid/schemas/montage.design-1.json"
    schema["title"] = FORMAT_ID
    return schema
