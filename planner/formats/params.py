"""The design parameters a user may set on any design, whatever its format: one definition.

:class:`DesignParams` is the set: friction μ, material and density, supports, ground height,
up axis, overlaps, the contact source and the contact tolerances. Every front end takes it
under the same names: the loader's keywords (:func:`planner.load_design`), the command line
(``montage validate``, ``plan``, ``submit``: :func:`add_arguments` derives the flags from the
fields), the API's upload and re-check (the service's design options are this model) and the
upload form (a test checks that its fields are these). A field left ``None`` keeps what the
file says, or the loader's default, which the design then lists under ``assumed``.

Units are the loader's: metres, radians, m², kg/m³, whatever the file's own units.
"""

from __future__ import annotations

import argparse
import math
import types
import typing
from typing import Any, Literal, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from planner.contact_config import CONTACT_OPTIONS


def _tolerance(description: str, lt: float | None = None) -> Any:
    """A contact tolerance of :class:`DesignParams`: unset (the loader's default) or a
    positive finite number, below ``lt`` where one is given."""
    return Field(default=None, description=description, gt=0.0, lt=lt, allow_inf_nan=False)


class DesignParams(BaseModel):
    """Parameters that override or complete what a design file says."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    friction: float | None = Field(
        default=None,
        gt=0.0,
        le=2.0,
        allow_inf_nan=False,
        description="Friction coefficient μ of dry joints (default: the file's, else 0.6).",
    )
    material: str | None = Field(
        default=None,
        min_length=1,
        max_length=100,
        description=(
            "Material of elements that name none (timber, stone, brick, concrete, steel, ...): "
            "picks their density."
        ),
    )
    density: float | None = Field(
        default=None,
        le=50_000.0,
        description="Density in kg/m³ of elements without their own mass or density.",
        gt=0.0,
        allow_inf_nan=False,
    )
    supports: list[str] = Field(
        default_factory=list,
        description="Ids of elements to mark as supports, beyond those the file marks.",
    )
    ground_z: float | None = Field(
        default=None,
        allow_inf_nan=False,
        description="Ground height in metres (default: the file's, else the lowest point).",
    )
    up_axis: Literal["auto", "y", "z"] = Field(
        default="auto", description="Up axis of the file: auto (as declared, else z), y or z."
    )
    overlaps: Literal["file", "error", "joints"] = Field(
        default="file",
        description=(
            "What interpenetrating elements mean: the file's choice, an error, or joints whose "
            "joinery is not modelled."
        ),
    )
    contacts: Literal["geometry", "file"] = Field(
        default="geometry",
        description="Where the contact graph comes from: the meshes, or the file's own list.",
    )
    plane_tolerance: float | None = _tolerance(
        "Largest gap (m) between two faces' planes for them to be in contact."
    )
    angle_tolerance: float | None = _tolerance(
        "Largest angle (rad) by which two contact faces may miss being parallel.", lt=math.pi / 4
    )
    min_area: float | None = _tolerance("Smallest area (m²) of one contact interface.")
    min_width: float | None = _tolerance("Smallest width (m) of one contact interface.")
    min_cover: float | None = _tolerance(
        "Smallest share of the smaller face that one interface covers."
    )
    overlap_tolerance: float | None = _tolerance(
        "Deepest overlap (m) of two elements that is still a contact."
    )
    patch_distance: float | None = _tolerance(
        "Largest distance (m) of a triangle from its planar patch's plane."
    )
    patch_angle: float | None = _tolerance(
        "Largest angle (rad) between a triangle's normal and its patch's.", lt=math.pi / 4
    )
    listed_loosening: float | None = _tolerance(
        "Factor on the plane and angle tolerances for a pair the file lists."
    )

    @field_validator("supports")
    @classmethod
    def _ids(cls, v: list[str]) -> list[str]:
        out = [s.strip() for s in v if s.strip()]
        for s in out:
            if len(s) > 200 or any(c.isspace() or c == "," for c in s):
                raise ValueError(f"not an element id: {s[:40]!r}")
        return out

    def load_options(self) -> dict[str, Any]:
        """Keyword arguments of :func:`planner.load_design`: the fields set, None left out."""
        out: dict[str, Any] = {}
        for name, value in self.model_dump().items():
            if value is None:
                continue
            out[name] = tuple(value) if name == "supports" else value
        return out


#: The fields that are contact tolerances (:class:`planner.contact_config.ContactConfig`).
TOLERANCE_FIELDS: tuple[str, ...] = tuple(
    n for n in DesignParams.model_fields if n in CONTACT_OPTIONS
)

#: Command-line flags whose name is not the field's, spelled as a user repeats them.
FLAG_NAMES: dict[str, str] = {"supports": "--support"}


def flag(name: str) -> str:
    """The command-line flag of a field: ``ground_z`` → ``--ground-z``."""
    return FLAG_NAMES.get(name, "--" + name.replace("_", "-"))


def _scalar(annotation: Any) -> tuple[Any, tuple[str, ...] | None]:
    """The argparse type and choices of a field's annotation."""
    if get_origin(annotation) in (typing.Union, types.UnionType):
        annotation = next(a for a in get_args(annotation) if a is not type(None))
    if get_origin(annotation) is Literal:
        return str, tuple(str(a) for a in get_args(annotation))
    return annotation, None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add one flag per :class:`DesignParams` field, with its description as the help."""
    group = parser.add_argument_group("design parameters (override or complete the file's)")
    for name, info in DesignParams.model_fields.items():
        help_text = info.description
        if name == "supports":
            group.add_argument(
                flag(name), dest=name, action="append", help=f"{help_text} (repeatable, or a,b,c)"
            )
            continue
        kind, choices = _scalar(info.annotation)
        group.add_argument(
            flag(name),
            dest=name,
            type=kind,
            choices=choices,
            default=info.default if choices else None,
            help=help_text,
        )


def from_arguments(args: argparse.Namespace) -> DesignParams:
    """The parameters of parsed flags (see :func:`add_arguments`); a ValueError in words."""
    values: dict[str, Any] = {}
    for name in DesignParams.model_fields:
        value = getattr(args, name, None)
        if value is None:
            continue
        if name == "supports":
            value = [s for group in value for s in str(group).split(",") if s.strip()]
        values[name] = value
    try:
        return DesignParams(**values)
    except ValidationError as exc:
        e = exc.errors()[0]
        where = flag(str(e["loc"][0])) if e.get("loc") else "a flag"
        raise ValueError(f"{where}: {e['msg']}") from exc
