"""The tolerances of contact detection (:mod:`planner.contacts`), one frozen value.

The loader takes them as keyword arguments (``load_design(src, overlap_tolerance=0.015)``),
the design keeps the ones it was loaded with, and ``montage validate`` prints them. Lengths in
metres, angles in radians, areas in m²; the defaults are the named constants of
:mod:`planner.constants`, where each says why it has its value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from planner import constants as K


@dataclass(frozen=True)
class ContactConfig:
    """How close two elements' faces must be to bear on each other, and how far they may overlap.

    Two elements are in face contact where a planar patch of one faces a planar patch of the
    other: normals antiparallel within ``angle_tolerance``, fitted planes within
    ``plane_tolerance`` of each other at the centroid of their overlap (or overlapping by up to
    ``overlap_tolerance`` more), and that overlap at least ``min_area`` large and ``min_width``
    wide. Solids that overlap deeper than ``overlap_tolerance`` interpenetrate.
    """

    plane_tolerance: float = K.CONTACT_PLANE_TOLERANCE
    """Largest gap (m) between two faces' fitted planes, at the centroid of their overlap, for
    them to be one contact (:data:`~planner.constants.CONTACT_PLANE_TOLERANCE`)."""

    angle_tolerance: float = K.CONTACT_ANGLE_TOLERANCE
    """Largest angle (rad) by which the two faces' normals may miss being antiparallel
    (:data:`~planner.constants.CONTACT_ANGLE_TOLERANCE`)."""

    min_area: float = K.CONTACT_MIN_AREA
    """Smallest area (m²) of one interface; smaller overlaps are edges or corners touching
    (:data:`~planner.constants.CONTACT_MIN_AREA`)."""

    min_width: float = K.CONTACT_MIN_WIDTH
    """Smallest width (m, twice the area over the perimeter) of one interface; narrower strips
    are elements meeting along an edge (:data:`~planner.constants.CONTACT_MIN_WIDTH`)."""

    min_cover: float = K.CONTACT_MIN_COVER
    """Smallest share of the smaller of the two faces that one interface covers; less is two
    faces that meet along an edge and overlap in a strip
    (:data:`~planner.constants.CONTACT_MIN_COVER`)."""

    overlap_tolerance: float = K.CONTACT_OVERLAP_TOLERANCE
    """Deepest overlap (m, the overlap's mean thickness) of two elements' solids that is still
    a contact, with its depth reported; deeper is an interpenetration, an error unless the pair
    is a declared joint (:data:`~planner.constants.CONTACT_OVERLAP_TOLERANCE`)."""

    patch_distance: float = K.PATCH_DISTANCE
    """Largest distance (m) of a triangle's vertices from the fitted plane of the patch it
    joins (:data:`~planner.constants.PATCH_DISTANCE`)."""

    patch_angle: float = K.PATCH_ANGLE
    """Largest angle (rad) between a triangle's normal and the normal of the patch it joins
    (:data:`~planner.constants.PATCH_ANGLE`)."""

    listed_loosening: float = K.LISTED_CONTACT_LOOSENING
    """Factor on ``plane_tolerance`` and ``angle_tolerance`` for a pair the file lists as a
    contact that they find no interface for
    (:data:`~planner.constants.LISTED_CONTACT_LOOSENING`)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{f.name} must be a positive finite number, not {value!r}")
        if self.angle_tolerance >= math.pi / 4 or self.patch_angle >= math.pi / 4:
            raise ValueError("angle tolerances must be below 45° (0.785 rad)")

    def loosened(self) -> ContactConfig:
        """The tolerances for a pair the file lists: plane distance and angle ``listed_loosening``
        times looser (the angle at most 30°)."""
        f = self.listed_loosening
        return replace(
            self,
            plane_tolerance=self.plane_tolerance * f,
            angle_tolerance=min(self.angle_tolerance * f, math.pi / 6),
        )

    def summary(self) -> dict[str, Any]:
        """The tolerances in the units a user reads: mm, degrees, cm²."""
        return {
            "plane_tolerance_mm": round(self.plane_tolerance * 1e3, 3),
            "angle_tolerance_deg": round(math.degrees(self.angle_tolerance), 3),
            "min_area_cm2": round(self.min_area * 1e4, 3),
            "min_width_mm": round(self.min_width * 1e3, 3),
            "min_cover": self.min_cover,
            "overlap_tolerance_mm": round(self.overlap_tolerance * 1e3, 3),
            "patch_distance_mm": round(self.patch_distance * 1e3, 3),
            "patch_angle_deg": round(math.degrees(self.patch_angle), 3),
        }


#: The keyword arguments of :func:`planner.load_design` that set a :class:`ContactConfig` field.
CONTACT_OPTIONS: tuple[str, ...] = tuple(f.name for f in fields(ContactConfig))
