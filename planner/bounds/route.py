"""A route for a mobile robot's base around what stands low on the ground (a start for P_full).

The straight line between two base positions may run through the foot of the structure:
around a support, elements stand on the ground, and a robot folded into its travel posture
(:mod:`planner.bounds.detour`) can pass under the shell but not through its foot. P_full,
started on that line, meets obstacles a metre deep that its half-space rows cannot push it
out of, and the subgoal falls to P_RRT. A driver steers around. This module finds that way on
a grid of the floor: the footprints of the placed elements' parts below the folded robot's
height, grown by its radius, are blocked; the cheapest 8-connected route (scipy's Dijkstra,
crossing a blocked cell costs as much as fifty free ones, so a start or goal inside a grown
footprint still leaves it the short way) is pulled tight into a few straight legs.

Pure geometry on numbers: the caller checks the path exactly and the NLP optimises it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.path import Path as MplPath
from numpy.typing import NDArray
from scipy import ndimage, sparse
from scipy.sparse import csgraph
from scipy.spatial import ConvexHull, QhullError

Array = NDArray[np.float64]

#: Edge length (m) of the floor grid.
CELL = 0.2

#: How far (m) beyond the start and goal the grid reaches (the room a route has to go round).
MARGIN = 4.0

#: A blocked cell costs this many free ones: the route leaves a grown footprint by its
#: shortest way and never crosses one it can go round.
BLOCKED_COST = 50.0


def footprint(vertices: Array, faces: NDArray[np.int64], below: float) -> Array | None:
    """(k, 2) convex outline on the floor of a mesh's part below height ``below``, or None
    when nothing of it is that low. The part is bounded by the vertices below and the points
    where edges cross the height."""
    V = np.asarray(vertices, dtype=float)
    low = V[:, 2] < below
    if not low.any():
        return None
    pts = [V[low, :2]]
    E = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    a, b = V[E[:, 0]], V[E[:, 1]]
    cross = (a[:, 2] < below) != (b[:, 2] < below)
    if cross.any():
        a, b = a[cross], b[cross]
        t = (below - a[:, 2]) / (b[:, 2] - a[:, 2])
        pts.append(a[:, :2] + t[:, None] * (b[:, :2] - a[:, :2]))
    P = np.concatenate(pts)
    try:
        return P[ConvexHull(P).vertices]
    except (QhullError, ValueError):  # a sliver: its points' box
        lo, hi = P.min(axis=0), P.max(axis=0) + 1e-3
        return np.array([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]])


def base_route(
    start: Array, goal: Array, outlines: Sequence[Array], radius: float, cell: float = CELL
) -> Array | None:
    """(m, 2) vertices of a route from ``start`` to ``goal`` (both (2,), first and last)
    around the ``outlines`` grown by ``radius``, or None when the straight line is clear."""
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    lo = np.minimum(start, goal) - MARGIN - radius
    hi = np.maximum(start, goal) + MARGIN + radius
    near = [P for P in outlines if np.all(P.min(axis=0) <= hi) and np.all(P.max(axis=0) >= lo)]
    if not near:
        return None
    shape = tuple(np.ceil((hi - lo) / cell).astype(int) + 1)
    gx, gy = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    centres = lo + cell * np.stack([gx.ravel(), gy.ravel()], axis=1)
    inside = np.zeros(shape[0] * shape[1], dtype=bool)
    for P in near:
        box = np.all(centres >= P.min(axis=0) - cell, axis=1) & np.all(
            centres <= P.max(axis=0) + cell, axis=1
        )
        if box.any():
            inside[box] |= MplPath(P).contains_points(centres[box])
    inside = inside.reshape(shape)
    if not inside.any():
        return None
    clear = ndimage.distance_transform_edt(~inside) * cell
    blocked = clear <= radius
    # Legs pulled tight may cut a cell into the grown footprint (the grid route hugs its rim).
    tight = clear <= radius - cell

    def cell_of(p: Array) -> tuple[int, int]:
        i = np.clip(np.round((p - lo) / cell).astype(int), 0, np.array(shape) - 1)
        return int(i[0]), int(i[1])

    def crossed(a: Array, b: Array, mask: NDArray[np.bool_]) -> int:
        """Cells of ``mask`` a straight leg from a to b passes (sampled at a third of a cell)."""
        m = max(2, int(np.ceil(np.linalg.norm(b - a) / (cell / 3))))
        idx = np.round((a + np.linspace(0, 1, m)[:, None] * (b - a) - lo) / cell).astype(int)
        idx = np.unique(np.clip(idx, 0, np.array(shape) - 1), axis=0)
        return int(mask[idx[:, 0], idx[:, 1]].sum())

    if crossed(start, goal, blocked) == 0:
        return None
    # The 8-connected grid as a sparse graph; an edge costs its length, times BLOCKED_COST
    # where it enters a blocked cell.
    ids = np.arange(blocked.size).reshape(shape)
    cost = np.where(blocked, BLOCKED_COST, 1.0).ravel()
    rows, cols, w = [], [], []
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        x0, x1 = max(0, -dx), shape[0] - max(0, dx)
        y0, y1 = max(0, -dy), shape[1] - max(0, dy)
        a, b = ids[x0:x1, y0:y1], ids[x0 + dx : x1 + dx, y0 + dy : y1 + dy]
        step = cell * float(np.hypot(dx, dy))
        a, b = a.ravel(), b.ravel()
        rows += [a, b]
        cols += [b, a]
        w += [step * cost[b], step * cost[a]]
    graph = sparse.csr_matrix(
        (np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))),
        shape=(blocked.size, blocked.size),
    )
    s, g = ids[cell_of(start)], ids[cell_of(goal)]
    dist, pred = csgraph.dijkstra(graph, indices=s, return_predecessors=True)
    if not np.isfinite(dist[g]):
        return None
    chain = [int(g)]
    while chain[-1] != s:
        chain.append(int(pred[chain[-1]]))
    cells = np.array(np.unravel_index(np.array(chain[::-1]), shape)).T
    pts = lo + cell * cells.astype(float)
    pts[0], pts[-1] = start, goal
    # Pulled tight: from each vertex, straight to the farthest point of the grid route that
    # a leg reaches crossing no more blocked cells than the route itself does between them.
    on_route = np.concatenate([[0], np.cumsum(tight[cells[:, 0], cells[:, 1]])])
    out, i = [pts[0]], 0
    while i < len(pts) - 1:
        j = len(pts) - 1
        while j > i + 1 and crossed(pts[i], pts[j], tight) > on_route[j + 1] - on_route[i]:
            j -= 1
        out.append(pts[j])
        i = j
    return np.array(out)
