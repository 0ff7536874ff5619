"""Seeds and the Voronoi diagram of the pavilion's cut, in plan.

Seeds are drawn at random with a density proportional to the surface's area element, then
moved a few Lloyd steps towards the area-weighted centroids of their cells: a partial
relaxation, so the cells become even in size but stay irregular, as BUGA's do. Voronoi edges
shorter than :data:`MIN_EDGE` on the shell are collapsed.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Voronoi, cKDTree

from planner.samples.pavilion._shape import Array, ShellShape

#: Samples across the plan's longer side in the relaxation's grid (about 100k inside).
GRID_SAMPLES = 400
#: Voronoi edges shorter than this fraction of the cell size are collapsed (0.15 m for
#: BUGA-sized cells): a joint that short is a sliver no fabricator would cut.
MIN_EDGE = 0.12


def plan_grid(shape: ShellShape) -> Array:
    """Regular sample points of the plan inside the outline."""
    half = shape.half_extent
    step = 2 * half.max() / GRID_SAMPLES
    gx = np.arange(-half[0] + step / 2, half[0], step)
    gy = np.arange(-half[1] + step / 2, half[1], step)
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel()])
    return pts[shape.rho(pts) < 1.0]


def relaxed_seeds(shape: ShellShape, count: int, iterations: int, seed: int) -> Array:
    """``count`` plan seeds, drawn by surface area density and relaxed ``iterations`` times."""
    grid = plan_grid(shape)
    weight = shape.area_density(grid)
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(grid), size=count, replace=False, p=weight / weight.sum())
    seeds = grid[pick].copy()
    for _ in range(iterations):
        owner = cKDTree(seeds).query(grid)[1]
        mass = np.bincount(owner, weights=weight, minlength=count)
        moved = (
            np.column_stack(
                [np.bincount(owner, weights=weight * grid[:, k], minlength=count) for k in range(2)]
            )
            / mass[:, None]
        )
        seeds = np.where((shape.rho(moved) < 1.0)[:, None], moved, seeds)
    return seeds


def voronoi_loops(shape: ShellShape, seeds: Array) -> tuple[Array, list[list[int]]]:
    """Plan Voronoi vertices and each seed's cell as a counter-clockwise vertex loop."""
    angle = np.linspace(0, 2 * np.pi, 96, endpoint=False)
    ring = 8.0 * shape.half_extent.max() * np.column_stack([np.cos(angle), np.sin(angle)])
    vor = Voronoi(np.vstack([seeds, ring]))
    loops = []
    for i, s in enumerate(seeds):
        region = vor.regions[vor.point_region[i]]
        assert region and -1 not in region, "a seed's cell is unbounded"
        d = vor.vertices[region] - s
        loops.append([region[j] for j in np.argsort(np.arctan2(d[:, 1], d[:, 0]))])
    return np.asarray(vor.vertices, dtype=float), loops


def collapse_short_edges(
    shape: ShellShape, V: Array, loops: list[list[int]], cell_size: float
) -> tuple[Array, list[list[int]]]:
    """Merge the ends of edges inside the outline shorter than :data:`MIN_EDGE` cells."""
    inside = shape.rho(V) < 1.0
    X = np.zeros((len(V), 3))
    X[inside] = shape.lift(shape.to_param(V[inside]))
    parent = list(range(len(V)))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    edges = sorted(
        {(min(a, b), max(a, b)) for lp in loops for a, b in zip(lp, lp[1:] + lp[:1], strict=True)}
    )
    for a, b in edges:
        if inside[a] and inside[b] and np.linalg.norm(X[a] - X[b]) < MIN_EDGE * cell_size:
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([find(a) for a in range(len(V))])
    merged = V.copy()
    for r in np.unique(roots):
        merged[r] = V[roots == r].mean(axis=0)
    out = []
    for lp in loops:
        mapped = [int(roots[a]) for a in lp]
        dedup = [a for j, a in enumerate(mapped) if a != mapped[j - 1]]
        assert len(dedup) >= 3, "collapsing short edges degenerated a cell"
        out.append(dedup)
    return merged, out


def rim_hits(shape: ShellShape, p: Array, q: Array) -> list[float]:
    """Parameters t in (0, 1) where the plan segment p → q crosses the rim ρ = 1."""
    t = np.linspace(0.0, 1.0, 9)
    g = shape.rho(p + t[:, None] * (q - p)) - 1.0
    out = []
    for k in np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:])):
        a, b, ga = t[k], t[k + 1], g[k]
        for _ in range(60):
            m = 0.5 * (a + b)
            gm = shape.rho((p + m * (q - p))[None])[0] - 1.0
            if (gm < 0) == (ga < 0):
                a, ga = m, gm
            else:
                b = m
        out.append(0.5 * (a + b))
    return out


def pull_in_from_rim(shape: ShellShape, V: Array, gap: float) -> Array:
    """Move Voronoi vertices inside the outline but within ``gap`` (m) of the rim inwards.

    Such a vertex would leave a sliver joint to the rim, and near a foot a cell that all but
    touches the ground at one point; pulled in (towards the apex), the rim is left to the
    cells that reach it.
    """
    U = shape.to_param(V)
    rho = np.linalg.norm(U, axis=1)
    reach = shape.radius(np.arctan2(U[:, 1], U[:, 0])) * shape.scale.min()  # ρ = 1 in metres
    near = (rho < 1.0) & ((1.0 - rho) * reach < gap)
    out = V.copy()
    target = 1.0 - gap / reach[near]
    out[near] = shape.plan(U[near] * (target / rho[near])[:, None])
    return out
