"""The cut of the shell into cells: the Voronoi diagram clipped to the outline.

Each cell's loop is its Voronoi vertices inside the outline and the points where its edges
cross the rim, with the rim between an exit and the next entry sampled along the outline.
The springings (where a foot's ground line ends and an opening's arch begins) are corners
of the outline and become corners of the cells that hold them; rim crossings too close to a
springing are pushed away along the rim, and corners too close to the rim are pulled in,
so every cell that reaches the ground does so with a face, not a point, and no other cell
comes near it.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.samples.pavilion._shape import Array, ShellShape
from planner.samples.pavilion._voronoi import (
    collapse_short_edges,
    pull_in_from_rim,
    rim_hits,
    voronoi_loops,
)

#: Longest straight piece of a cell's rim, in cell sizes, before it is subdivided along the
#: outline: 0.75 m for BUGA-sized cells, so a rim follows the curve within a centimetre.
RIM_SPACING = 0.6
#: Least distance along the rim between a springing and a cell corner beside it, in cell
#: sizes (0.3 m for BUGA-sized cells): the arch has risen over 10 cm there, well clear
#: of any contact tolerance.
SPRINGING_CLEARANCE = 0.25
#: Least distance of a cell corner inside the outline from the rim, in cell sizes (0.15 m
#: for BUGA-sized cells): no sliver joints at the rim, and only the cells that reach a
#: foot's ground line come near the ground (the others stay over 10 cm above it).
RIM_GAP = 0.12

Item = tuple[str, int, int, int]  # ("v", vertex, 0, 0) or ("x", lo, hi, j): a corner's key
Arc = tuple[int, int, float, float]  # cell, position of its exit in the loop, θ exit, θ entry


@dataclass(frozen=True, eq=False)
class Tessellation:
    """Cells on the parameter disk.

    Attributes:
        points: (m, 2) parameter coordinates of the cell corners.
        grounded: (m,) the corner lies on a foot's ground line (z = 0).
        cells: corner loops, counter-clockwise seen from above, one per cell.
        centres: (n, 2) parameter coordinates of each cell's centre.
    """

    points: Array
    grounded: NDArray[np.bool_]
    cells: tuple[tuple[int, ...], ...]
    centres: Array


def _angle(u: Array) -> float:
    return float(np.arctan2(u[1], u[0]))


def _clip(
    shape: ShellShape, loops: list[list[int]], V: Array
) -> tuple[list[list[Item]], dict[Item, Array], list[list[int]]]:
    """Each cell's loop as inside vertices and rim crossings, and where it exits the outline."""
    inside = shape.rho(V) < 1.0
    hits: dict[tuple[int, int], list[float]] = {}
    points: dict[Item, Array] = {}
    cells: list[list[Item]] = []
    exits: list[list[int]] = []
    for lp in loops:
        items: list[Item] = []
        out: list[int] = []
        state = bool(inside[lp[0]])
        for a, b in zip(lp, lp[1:] + lp[:1], strict=True):
            if inside[a]:
                items.append(("v", a, 0, 0))
                state = True
            lo, hi = min(a, b), max(a, b)
            if (lo, hi) not in hits:
                hits[(lo, hi)] = rim_hits(shape, V[lo], V[hi])
                for j, t in enumerate(hits[(lo, hi)]):
                    u = shape.to_param((V[lo] + t * (V[hi] - V[lo]))[None])[0]
                    points[("x", lo, hi, j)] = u / np.linalg.norm(u)
            order = range(len(hits[(lo, hi)]))
            for j in order if a == lo else reversed(order):
                if state:
                    out.append(len(items))
                items.append(("x", lo, hi, j))
                state = not state
        cells.append(items)
        exits.append(out)
    return cells, points, exits


def _clear_springings(shape: ShellShape, points: dict[Item, Array], clearance: float) -> None:
    """Push rim crossings away from the springings, to ``clearance`` metres along the rim."""
    keys = sorted(points)
    theta = np.array([_angle(points[k]) for k in keys])
    probe = 1e-3
    for sigma in shape.ground.ravel().tolist():
        for side in (-1.0, 1.0):
            a, b = sorted((sigma, sigma + side * probe))
            rate = shape.rim_length(a, b) / probe
            gap = clearance / rate
            rel = side * (np.mod(theta - sigma + np.pi, 2 * np.pi) - np.pi)
            near = np.flatnonzero((rel >= 0.0) & (rel < gap))
            if len(near) > 1:
                raise ValueError("two cell corners crowd a springing; try another seed")
            for i in near:
                theta[i] = sigma + side * gap
                points[keys[i]] = np.array([np.cos(theta[i]), np.sin(theta[i])])


def _on_foot(shape: ShellShape, theta: float) -> bool:
    ground = shape.ground
    rel = np.mod(theta - ground[:, 0], 2 * np.pi)
    return bool(np.any(rel <= ground[:, 1] - ground[:, 0]))


def tessellate(shape: ShellShape, seeds: Array, cell_size: float) -> Tessellation:
    """Clip the plan seeds' Voronoi diagram to the outline and sample the cells' rims.

    ``cell_size`` (m, the square root of a cell's mean area) scales the collapse of short
    edges, the rim's sampling and the springings' clearance.
    """
    V, loops = collapse_short_edges(shape, *voronoi_loops(shape, seeds), cell_size)
    V = pull_in_from_rim(shape, V, RIM_GAP * cell_size)
    cells, points, exits = _clip(shape, loops, V)
    _clear_springings(shape, points, SPRINGING_CLEARANCE * cell_size)
    U = shape.to_param(V)
    index: dict[tuple[object, ...], int] = {}
    coords: list[Array] = []
    grounded: list[bool] = []

    def add(key: tuple[object, ...], u: Array, on_ground: bool) -> int:
        if key not in index:
            index[key] = len(coords)
            coords.append(u)
            grounded.append(on_ground)
        return index[key]

    loops_out: list[tuple[int, ...]] = []
    for c, items in enumerate(cells):
        loop: list[int] = []
        for i, it in enumerate(items):
            if it[0] == "v":
                loop.append(add(it, U[it[1]], False))
                continue
            u = points[it]
            loop.append(add(it, u, _on_foot(shape, _angle(u))))
            if i in exits[c]:
                nxt = points[items[(i + 1) % len(items)]]
                t0 = _angle(u)
                t1 = t0 + float(np.mod(_angle(nxt) - t0, 2 * np.pi))
                loop += _rim_points(shape, (c, i, t0, t1), RIM_SPACING * cell_size, add)
        loops_out.append(tuple(loop))
    P = np.array(coords)
    plan = shape.plan(P)
    centres = shape.to_param(np.array([_centroid(plan[list(lp)]) for lp in loops_out]))
    return Tessellation(P, np.array(grounded), tuple(loops_out), centres)


def _rim_points(
    shape: ShellShape,
    arc: Arc,
    spacing: float,
    add: Callable[[tuple[object, ...], Array, bool], int],
) -> list[int]:
    """The corners along one cell's rim between its exit and entry crossings (exclusive)."""
    c, i, t0, t1 = arc
    springs = sorted(
        t0 + float(rel)
        for sigma in shape.ground.ravel()
        if 0.0 < (rel := np.mod(sigma - t0, 2 * np.pi)) < t1 - t0
    )
    marks = [t0, *springs, t1]
    loop: list[int] = []
    for k, (a, b) in enumerate(itertools.pairwise(marks)):
        n = max(1, int(np.ceil(shape.rim_length(a, b) / spacing)))
        for m in range(1, n):
            t = a + (b - a) * m / n
            loop.append(
                add(("r", c, i, k, m), np.array([np.cos(t), np.sin(t)]), _on_foot(shape, t))
            )
        if k < len(springs):
            loop.append(add(("s", c, i, k), np.array([np.cos(b), np.sin(b)]), True))
    return loop


def _centroid(P: Array) -> Array:
    x, y = P[:, 0], P[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    return np.array([((x + x1) * cross).sum(), ((y + y1) * cross).sum()]) / (3 * cross.sum())
