"""A hemispherical masonry dome with an oculus, in rings of trapezoidal voussoirs.

Every block lies between two cones through the dome's centre (its bed joints), two meridian
planes (its head joints) and two planar quads inscribed in the intrados and extrados
spheres, so all six faces are planar and each joint is one exact quad shared by two blocks.
The head joints line up from ring to ring (staggering them would make the bed joints of
neighbouring rings different planes). The first ring's bed lies in z = 0, on the ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.samples._blocks import extents, ring_block
from planner.samples._spec import dry_masonry
from planner.samples._types import GeneratedDesign, between, check_fields, param, positive, require


@dataclass(frozen=True)
class DomeParams:
    """Parameters of :func:`build_dome`."""

    rings: int = param(6, "Number of rings from the ground to the oculus.", between(1, 100))
    blocks_per_ring: int = param(20, "Voussoirs in each ring.", between(3, 500))
    radius: float = param(4.0, "Radius of the intrados (m).", positive)
    thickness: float = param(0.4, "Radial thickness of the shell (m).", positive)
    oculus: float = param(
        72.0, "Elevation of the oculus' rim above the springing (degrees).", lambda v: 0 < v < 90
    )

    def __post_init__(self) -> None:
        check_fields(self)
        require({"thickness": self.thickness < self.radius}, self)


def _point(r: float, azimuth: float, elevation: float) -> list[float]:
    ce = 1.0 if elevation == 0 else float(np.cos(elevation))
    se = 0.0 if elevation == 0 else float(np.sin(elevation))
    return [r * ce * float(np.cos(azimuth)), r * ce * float(np.sin(azimuth)), r * se]


def build_dome(p: DomeParams) -> GeneratedDesign:
    """Generate the dome: voussoirs ``r<ring>-b<index>`` from the ground ring up."""
    r_in, r_out = p.radius, p.radius + p.thickness
    elevations = np.radians(p.oculus) * np.arange(p.rings + 1) / p.rings
    azimuths = 2 * np.pi * np.arange(p.blocks_per_ring + 1) / p.blocks_per_ring
    azimuths[-1] = 0.0  # the last joint is the first, bit for bit
    meshes, supports = {}, []
    for i in range(p.rings):
        for j in range(p.blocks_per_ring):
            key = f"r{i:02d}-b{j:02d}"
            meshes[key] = ring_block(
                _point,
                (r_in, r_out),
                (azimuths[j], azimuths[j + 1]),
                (elevations[i], elevations[i + 1]),
            )
            if i == 0:
                supports.append(key)
    lo, hi = extents(list(meshes.values()))
    figures = {
        "rings": p.rings,
        "diameter_m": float(hi[0] - lo[0]),
        "height_m": float(hi[2]),
        "oculus_diameter_m": 2 * r_in * float(np.cos(np.radians(p.oculus))),
    }
    return dry_masonry("dome", p, meshes, supports, figures)
