"""Typed errors for bad input.

Every error names the place it is about: the file inside an upload, the element,
the field. The CLI prints ``str(error)``; the API maps ``to_problem()`` to an RFC 9457
problem document. Planning failures are *not* exceptions: they are statuses with reasons.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


class DesignError(Exception):
    """A design (upload, bundle, file) that cannot be turned into a :class:`~planner.design.Design`.

    Attributes:
        message: what is wrong, in words for an architect.
        element: id of the element it is about, when there is one.
        field: the field (``elements[3].pose.quaternion_wxyz``) or file path it is about.
        code: a stable machine-readable code (``mesh-empty``, ``zip-unsafe-path``, ...).
        others: further element ids involved (the second element of an overlap).
    """

    code = "design-invalid"

    def __init__(
        self,
        message: str,
        *,
        element: str | None = None,
        field: str | None = None,
        others: tuple[str, ...] = (),
        code: str | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.element = element
        self.field = field
        self.others = others
        if code is not None:
            self.code = code

    def __str__(self) -> str:
        where = []
        if self.element is not None:
            where.append(f"element {self.element!r}")
        if self.field is not None:
            where.append(self.field)
        prefix = f"{', '.join(where)}: " if where else ""
        return f"{prefix}{self.message}"

    def to_problem(self) -> dict[str, Any]:
        """The error as the body of an RFC 9457 problem detail (without status)."""
        problem: dict[str, Any] = {
            "type": f"https://montage.invalid/problems/{self.code}",
            "title": type(self).__name__,
            "detail": str(self),
            "code": self.code,
        }
        if self.element is not None:
            problem["element"] = self.element
        if self.field is not None:
            problem["field"] = self.field
        if self.others:
            problem["others"] = list(self.others)
        return problem


class UnsupportedFormatError(DesignError):
    """The file is none of the accepted design formats."""

    code = "format-unsupported"


class UnsafeArchiveError(DesignError):
    """A ZIP that tries to escape its folder, holds links, or unpacks too large."""

    code = "archive-unsafe"


class SchemaError(DesignError):
    """``design.json`` does not follow the ``montage.design/1`` schema."""

    code = "schema-invalid"


class MeshError(DesignError):
    """A mesh file that is missing, does not parse, is empty, degenerate or not finite."""

    code = "mesh-invalid"


class GeometryError(DesignError):
    """Elements that cannot stand together: overlapping, unsupported, outside the site."""

    code = "geometry-invalid"


@dataclass(frozen=True)
class OverlapPair:
    """Two elements whose solids overlap.

    Attributes:
        a, b: the element ids (``a < b``).
        depth: how deep, m: the overlap's mean thickness (its volume over the area of its
            bounding box's largest face).
    """

    a: str
    b: str
    depth: float


class InterpenetrationError(GeometryError):
    """Elements whose solids overlap deeper than the overlap tolerance, every such pair named.

    Attributes:
        pairs: the offending pairs, deepest first.
        tolerance: the overlap tolerance (m) they exceed.
    """

    code = "elements-interpenetrate"

    def __init__(self, pairs: tuple[OverlapPair, ...], tolerance: float) -> None:
        pairs = tuple(sorted(pairs, key=lambda p: (-p.depth, p.a, p.b)))
        listed = "; ".join(f"{p.a!r} and {p.b!r} by {p.depth * 1e3:.1f} mm" for p in pairs)
        what = (
            "two elements interpenetrate"
            if len(pairs) == 1
            else (f"{len(pairs)} pairs of elements interpenetrate")
        )
        message = (
            f"{what}, deeper than the overlap tolerance of {tolerance * 1e3:.1f} mm: {listed}. "
            "Move them apart; or, if these faces are meant to touch and the overlap is the "
            "export's inaccuracy, raise the overlap tolerance (the load option "
            f"overlap_tolerance, in metres) above {pairs[0].depth * 1e3:.1f} mm; or, if they are "
            "joints whose joinery (lap, notch) the meshes leave out, declare them in "
            'design.json \'joints\' or set "overlaps": "joints".'
        )
        ids = sorted({e for p in pairs for e in (p.a, p.b)} - {pairs[0].a})
        super().__init__(message, element=pairs[0].a, field="elements", others=tuple(ids))
        self.pairs = pairs
        self.tolerance = tolerance

    def __str__(self) -> str:
        return f"elements: {self.message}"

    def to_problem(self) -> dict[str, Any]:
        """The problem document, with every pair and its depth."""
        problem = super().to_problem()
        problem["pairs"] = [
            {"a": p.a, "b": p.b, "depth_m": p.depth, "depth_mm": round(p.depth * 1e3, 1)}
            for p in self.pairs
        ]
        problem["overlap_tolerance_m"] = self.tolerance
        return problem
