"""A semicircular barrel vault in running bond, springing from the ground.

Each course of voussoirs runs along the vault's axis (y) between two radial joint planes,
which are shared whole by the neighbouring courses; the blocks of a course are offset by half
a block from the next course's, with half blocks at the ends, so the bed joints overlap
partly and the head joints never line up. Dry joints; the two lowest courses rest on the
ground with horizontal beds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.samples._blocks import extents, ring_block, running_bond
from planner.samples._spec import dry_masonry
from planner.samples._types import GeneratedDesign, between, check_fields, param, positive, require


@dataclass(frozen=True)
class VaultParams:
    """Parameters of :func:`build_vault`."""

    courses: int = param(
        9, "Voussoir courses around the semicircle (odd: a crown course).", between(3, 200)
    )
    blocks: int = param(5, "Full blocks per course along the axis.", between(1, 200))
    block_length: float = param(0.8, "Length of a full block along the axis, y (m).", positive)
    span: float = param(3.0, "Clear span, the intrados' diameter (m).", positive)
    thickness: float = param(0.35, "Radial thickness of the vault (m).", positive)

    def __post_init__(self) -> None:
        check_fields(self)
        require({"thickness": self.thickness < self.span}, self)


def build_vault(p: VaultParams) -> GeneratedDesign:
    """Generate the vault: blocks ``k<course>-b<index>`` from the right springing over."""
    r_in, r_out = p.span / 2, p.span / 2 + p.thickness
    angles = np.pi * np.arange(p.courses + 1) / p.courses
    trig = [(float(np.cos(a)), float(np.sin(a))) for a in angles]
    trig[0], trig[-1] = (1.0, 0.0), (-1.0, 0.0)
    half_length = p.blocks * p.block_length / 2

    def point(r: float, cs: tuple[float, float], y: float) -> list[float]:
        return [r * cs[0], y - half_length, r * cs[1]]

    meshes, supports = {}, []
    for k in range(p.courses):
        for i, along in enumerate(running_bond(p.blocks, k, p.block_length)):
            key = f"k{k:02d}-b{i:02d}"
            meshes[key] = ring_block(point, (r_in, r_out), (trig[k], trig[k + 1]), along)
            if k in (0, p.courses - 1):
                supports.append(key)
    lo, hi = extents(list(meshes.values()))
    figures = {
        "courses": p.courses,
        "clear_span_m": p.span,
        "length_m": float(hi[1] - lo[1]),
        "height_m": float(hi[2]),
    }
    return dry_masonry("vault", p, meshes, supports, figures)
