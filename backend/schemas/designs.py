"""Designs over the API: what an upload may say, and what a stored design looks like."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

Overlaps = Literal["file", "error", "joints"]
UpAxis = Literal["auto", "y", "z"]


class DesignOptions(BaseModel):
    """How the upload is read (the options of ``planner.load_design``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    supports: list[str] = Field(default_factory=list, description="Element ids marked supports.")
    overlaps: Overlaps = Field(
        default="file", description="Interpenetrating elements: the file's choice, error, joints."
    )
    up_axis: UpAxis = Field(default="auto", description="Up axis of the file.")


class DesignFigures(BaseModel):
    """The loaded design's figures (``Design.summary()``): counts, mass, bounds, contact graph."""

    model_config = ConfigDict(extra="allow")

    name: str
    format: str = Field(description="How it was read: bundle, gltf, 3dm, elements-json.")
    elements: int
    supports: int
    on_ground: int
    marked_supports: int
    total_mass_kg: float
    bbox_min: list[float]
    bbox_max: list[float]
    contacts: int
    joints: int
    contact_area_m2: float
    components: int = Field(description="Connected components of the contact graph.")
    components_with_support: int
    largest_component: int
    degree_min: int
    degree_mean: float
    degree_max: int
    isolated: list[str]
    ground_z: float | None
    joint_model: str
    friction: float
    warnings: list[str]


class DesignPublic(BaseModel):
    """A stored design."""

    id: int
    name: str
    filename: str = Field(description="The uploaded file's name.")
    format: str
    content_hash: str = Field(description="sha256 of the design's content, as the loader gives it.")
    size_bytes: int
    elements: int
    options: DesignOptions
    valid: bool = Field(default=True, description="Stored designs loaded and validated.")
    summary: DesignFigures
    created_at: datetime


class DesignsPublic(BaseModel):
    """A page of designs, newest first."""

    data: list[DesignPublic]
    count: int = Field(description="All designs of the account.")
