"""A semicircular masonry arch: voussoirs on two springer blocks standing on the ground.

The voussoirs are wedges between radial joint planes, so each joint is one exact quad shared
by the two stones; the springing joints are horizontal and rest on the springers' top faces.
Dry joints: compression and friction only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.samples._blocks import box, extents, ring_block
from planner.samples._spec import dry_masonry
from planner.samples._types import GeneratedDesign, between, check_fields, param, positive, require


@dataclass(frozen=True)
class ArchParams:
    """Parameters of :func:`build_arch`."""

    voussoirs: int = param(
        13, "Number of voussoirs (odd gives a keystone at the crown).", between(3, 200)
    )
    span: float = param(
        4.0, "Clear span between the springers, the intrados' diameter (m).", positive
    )
    depth: float = param(0.45, "Radial depth of the voussoirs (m).", positive)
    width: float = param(0.6, "Width of the arch across its plane, along y (m).", positive)
    springer_height: float = param(1.0, "Height of the springer blocks (m).", positive)
    springer_overhang: float = param(
        0.3, "How far the springers reach beyond the extrados (m).", lambda v: v >= 0
    )

    def __post_init__(self) -> None:
        check_fields(self)
        require({"depth": self.depth < self.span}, self)


def build_arch(p: ArchParams) -> GeneratedDesign:
    """Generate the arch: springers ``springer-l`` / ``springer-r``, voussoirs ``v-00``… from
    the right springing to the left."""
    r_in, r_out, z0, w = p.span / 2, p.span / 2 + p.depth, p.springer_height, p.width / 2
    meshes = {
        "springer-l": box([-r_out - p.springer_overhang, -w, 0.0], [-r_in, w, z0]),
        "springer-r": box([r_in, -w, 0.0], [r_out + p.springer_overhang, w, z0]),
    }
    angles = np.linspace(0.0, np.pi, p.voussoirs + 1)
    angles[-1] = np.pi
    digits = len(str(p.voussoirs - 1))

    def point(r: float, theta: float, y: float) -> list[float]:
        c, s = (
            (1.0, 0.0)
            if theta == 0
            else (-1.0, 0.0)
            if theta == np.pi
            else (np.cos(theta), np.sin(theta))
        )
        return [r * c, y, z0 + r * s]

    for i in range(p.voussoirs):
        meshes[f"v-{i:0{digits}d}"] = ring_block(
            point, (r_in, r_out), (angles[i], angles[i + 1]), (-w, w)
        )
    lo, hi = extents(list(meshes.values()))
    figures = {
        "voussoirs": p.voussoirs,
        "clear_span_m": p.span,
        "length_m": float(hi[0] - lo[0]),
        "height_m": float(hi[2]),
        "rise_m": p.span / 2,
    }
    return dry_masonry(
        "arch", p, dict(sorted(meshes.items())), ["springer-l", "springer-r"], figures
    )
