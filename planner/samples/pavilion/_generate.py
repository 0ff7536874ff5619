"""The BUGA-like pavilion (paper §V-A): a segmented timber shell of hollow cassettes.

The BUGA Wood pavilion spans about 30 m over three feet and is built from 376 geometrically
unique timber cassettes. This generator makes a shell of that kind: a dome on three (or more)
feet with an arched opening between each two, its bays' depth tuned to the shell's area, cut
by a relaxed Voronoi diagram into mostly five- to seven-sided cells, each thickened into a
hollow cassette that shares its side faces exactly with its neighbours. The paper plans with
every element scaled to 80 % about its centroid; ``scale`` does the same, after which the
segments no longer touch each other or the ground.
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass

import numpy as np
import trimesh

from planner.samples._spec import make_design
from planner.samples._types import (
    GeneratedDesign,
    SampleParameterError,
    between,
    check_fields,
    param,
    positive,
    require,
)
from planner.samples.pavilion._cassette import Cassette, cassettes
from planner.samples.pavilion._shape import ShellShape, make_shape
from planner.samples.pavilion._tessellation import tessellate
from planner.samples.pavilion._voronoi import relaxed_seeds

log = logging.getLogger(__name__)

#: Search range of the openings' crown distance from the apex (normalised): it sets the
#: shell's area.
CROWN_RANGE = (0.05, 0.98)


@dataclass(frozen=True)
class PavilionParams:
    """Parameters of :func:`build_pavilion`."""

    segments: int = param(376, "Number of cassettes (BUGA: 376).", between(20, 5000))
    span: float = param(30.0, "Extent of the shell along x (m).", positive)
    across: float = param(32.0, "Extent of the shell along y (m).", positive)
    height: float = param(7.0, "Height of the mid-surface's apex above the ground (m).", positive)
    area: float = param(600.0, "Mid-surface area the openings' depth is tuned to (m²).", positive)
    feet: int = param(
        3, "Number of feet (support regions) the shell stands on, 3 to 7.", between(3, 7)
    )
    foot_length: float = param(
        5.0, "Length of each foot's ground line along the rim (m).", positive
    )
    thickness: float = param(0.3, "Depth of a cassette, top plate to bottom plate (m).", positive)
    plate: float = param(0.04, "Thickness of a cassette's top and bottom plates (m).", positive)
    rim: float = param(0.08, "Least thickness of a cassette's side walls (m).", positive)
    relax: int = param(
        5, "Lloyd relaxation steps of the seeds: more gives more even cells.", between(0, 200)
    )
    seed: int = param(376, "Random seed of the tessellation.")
    scale: float = param(
        1.0,
        "Scale of each segment about its own centroid (the paper used 0.8); below 1 "
        "the segments no longer touch.",
        lambda v: 0 < v <= 1.0,
    )

    def __post_init__(self) -> None:
        check_fields(self)
        require(
            {
                "thickness": self.thickness < 0.1 * min(self.span, self.across),
                "plate": 2 * self.plate < self.thickness,
            },
            self,
        )


def _shape_for_area(p: PavilionParams) -> ShellShape:
    def shape(crown: float) -> ShellShape:
        return make_shape(
            feet=p.feet,
            span=p.span,
            across=p.across,
            height=p.height,
            foot_length=p.foot_length,
            crown=crown,
        )

    grid = np.linspace(*CROWN_RANGE, 32)
    areas = np.array([shape(d).area() for d in grid])
    first = int(np.argmin(areas))  # below it, deeper bays need a larger dome: not this branch
    if not areas[first] <= p.area <= areas[-1]:
        raise SampleParameterError(
            "area",
            f"{p.area} m² is not reachable with this span, width, height and number of feet "
            f"({areas[first]:.0f} to {areas[-1]:.0f} m²)",
        )
    k = first + int(np.searchsorted(areas[first:], p.area))
    lo, hi = grid[max(k - 1, first)], grid[k]
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if shape(mid).area() < p.area else (lo, mid)
    return shape(0.5 * (lo + hi))


def _mesh(c: Cassette, scale: float) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(c.vertices, c.faces, process=False)
    if scale != 1.0:
        centre = mesh.center_mass
        mesh = trimesh.Trimesh(centre + scale * (c.vertices - centre), c.faces, process=False)
    return mesh


def build_pavilion(p: PavilionParams) -> GeneratedDesign:
    """Generate the pavilion for a parameter set (deterministic: same parameters, same bytes).

    Segments are named ``seg-000``… from the ground up (by height, then around the apex).
    ``support`` marks the segments whose feet stand on the ground at full scale.
    """
    shape = _shape_for_area(p)
    seeds = relaxed_seeds(shape, p.segments, p.relax, p.seed)
    tess = tessellate(shape, seeds, float(np.sqrt(p.area / p.segments)))
    cells = cassettes(shape, tess, p.thickness, p.plate, p.rim)
    centre = shape.lift(tess.centres)
    around = np.arctan2(centre[:, 1] - shape.offset[1], centre[:, 0] - shape.offset[0])
    order = np.lexsort((around, np.round(centre[:, 2], 1)))
    width = len(str(len(cells) - 1))
    meshes, supports = {}, []
    for rank, i in enumerate(order):
        element_id = f"seg-{rank:0{width}d}"
        meshes[element_id] = _mesh(cells[i], p.scale)
        if cells[i].grounded:
            supports.append(element_id)
    log.debug("pavilion: %d segments, %d on the ground", len(meshes), len(supports))
    figures = _figures(p, shape, list(meshes.values()), sum(c.mid_area for c in cells))
    figures["ground_segments"] = len(supports)
    return make_design(
        name=f"pavilion-{p.segments}",
        generator="pavilion",
        parameters=asdict(p),
        seed=p.seed,
        material="timber",
        joint_model="connected",
        meshes=meshes,
        supports=supports,
        figures=figures,
    )


def _figures(
    p: PavilionParams, shape: ShellShape, meshes: list[trimesh.Trimesh], mid_area: float
) -> dict[str, object]:
    V = np.vstack([m.vertices for m in meshes])
    lo, hi = V.min(axis=0), V.max(axis=0)
    volumes = [float(m.volume) for m in meshes]
    return {
        "segments": len(meshes),
        "span_m": float(hi[0] - lo[0]),
        "across_m": float(hi[1] - lo[1]),
        "height_m": float(hi[2]),
        "mid_surface_area_m2": float(mid_area),
        "thickness_m": p.thickness,
        "feet": p.feet,
        "volume_min_m3": min(volumes),
        "volume_max_m3": max(volumes),
        "volume_total_m3": float(sum(volumes)),
        "opening_crown_height_m": shape.crown_height,
        "triangles_max": max(len(m.faces) for m in meshes),
    }
