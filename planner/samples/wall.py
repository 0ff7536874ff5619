"""A straight masonry wall in running bond: courses stacked exactly, half blocks at the ends.

Each course rests on the one below with coplanar bed joints offset by half a block; head
joints inside a course are exact shared faces. Dry joints; the first course stands on the
ground.
"""

from __future__ import annotations

from dataclasses import dataclass

from planner.samples._blocks import box, extents, running_bond
from planner.samples._spec import dry_masonry
from planner.samples._types import GeneratedDesign, between, check_fields, param, positive


@dataclass(frozen=True)
class WallParams:
    """Parameters of :func:`build_wall`."""

    courses: int = param(9, "Number of courses.", between(1, 200))
    blocks: int = param(
        4, "Full blocks per course (offset courses hold one more piece).", between(1, 200)
    )
    block_length: float = param(0.8, "Length of a full block along the wall, x (m).", positive)
    block_height: float = param(0.3, "Height of a course (m).", positive)
    thickness: float = param(0.3, "Thickness of the wall, y (m).", positive)
    material: str = param(
        "stone", "Material of the blocks (stone or brick).", lambda v: v in ("stone", "brick")
    )

    def __post_init__(self) -> None:
        check_fields(self)


def build_wall(p: WallParams) -> GeneratedDesign:
    """Generate the wall: blocks ``c<course>-b<index>`` from the bottom course up, along +x."""
    meshes = {}
    supports = []
    half_length = p.blocks * p.block_length / 2
    for c in range(p.courses):
        z0, z1 = c * p.block_height, (c + 1) * p.block_height
        for i, (x0, x1) in enumerate(running_bond(p.blocks, c, p.block_length)):
            key = f"c{c:02d}-b{i:02d}"
            corner = [x0 - half_length, -p.thickness / 2, z0]
            meshes[key] = box(corner, [x1 - half_length, p.thickness / 2, z1])
            if c == 0:
                supports.append(key)
    lo, hi = extents(list(meshes.values()))
    figures = {
        "courses": p.courses,
        "length_m": float(hi[0] - lo[0]),
        "height_m": float(hi[2]),
        "half_blocks": 2 * (p.courses // 2),
    }
    return dry_masonry("wall", p, meshes, supports, figures, material=p.material)
