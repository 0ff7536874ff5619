"""Designs over the API: what an upload may say, and what a stored design looks like."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from fastapi import UploadFile
from pydantic import BaseModel, ConfigDict, Field, create_model
from pydantic.fields import FieldInfo

from planner.formats.params import DesignParams

Overlaps = Literal["file", "error", "joints"]
UpAxis = Literal["auto", "y", "z"]


class DesignOptions(DesignParams):
    """How the upload is read: the design parameters of ``planner.load_design``, one set for the
    command line, the API and the upload form (:class:`planner.formats.params.DesignParams`)."""


def _form_field(name: str, info: FieldInfo) -> tuple[Any, Any]:
    if name == "supports":
        return (
            str | None,
            Field(
                default=None,
                max_length=100_000,
                description="Comma-separated ids to mark supports.",
            ),
        )
    return (info.annotation, info)


#: The upload's form: the file, a name, and every design parameter under its own name.
DesignUploadForm = create_model(  # type: ignore[call-overload]
    "DesignUploadForm",
    __config__=ConfigDict(extra="forbid"),
    __doc__="A design upload: the file, a display name and the design parameters.",
    file=(
        UploadFile,
        Field(description="A .zip bundle, .glb/.gltf, .3dm, .ifc or COMPAS assembly .json."),
    ),
    name=(str | None, Field(default=None, max_length=200, description="Display name.")),
    **{n: _form_field(n, i) for n, i in DesignParams.model_fields.items()},
)


class AssumedPublic(BaseModel):
    """A parameter the file left out and the loader chose (set it to change it)."""

    parameter: str = Field(description="The parameter's name, as the upload and the CLI set it.")
    value: str | float = Field(description="The value taken (kg/m³, m).")
    why: str = Field(description="What the file lacks, in words.")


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
    assumed: list[AssumedPublic] = Field(
        default_factory=list, description="Parameters the loader chose: set them to change them."
    )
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
