"""A design's preview as SVG: every element's outline in an axonometric view, far ones first.

The upload page shows it as soon as a design is stored, with no WebGL: each element is drawn as
the convex outline of its projected vertices (exact for the convex blocks of the samples, a
fair silhouette otherwise), painted back to front, shaded by height; the stock area is drawn on
the ground.
"""

from __future__ import annotations

from html import escape

import numpy as np
from numpy.typing import NDArray

from frontend import _colours as C
from planner.design import Design

Array = NDArray[np.float64]

#: Direction from the design towards the viewer: from the front left, above.
VIEW = np.array([-0.55, -1.0, 0.75])
#: Width of the drawing in SVG units (the height follows the design's proportions).
WIDTH = 640.0
MARGIN = 12.0


def _basis() -> tuple[Array, Array, Array]:
    v = VIEW / np.linalg.norm(VIEW)
    forward = -v
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return right, up, forward


def hull_2d(points: Array) -> Array:
    """(k, 2) convex hull of 2-D points, counter-clockwise (Andrew's monotone chain)."""
    pts = np.unique(np.round(points, 9), axis=0)
    if len(pts) <= 2:
        return pts
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    pts = pts[order]

    def cross(o: Array, a: Array, b: Array) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    lower: list[Array] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[Array] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def preview_svg(design: Design, title: str | None = None) -> str:
    """The SVG text of a design's preview."""
    right, up, forward = _basis()
    shapes: list[tuple[float, Array, str, str]] = []
    z = np.array([e.com_world[2] for e in design.elements]) if design.elements else np.zeros(0)
    z_lo, z_hi = (float(z.min()), float(z.max())) if len(z) else (0.0, 1.0)
    for e, ez in zip(design.elements, z, strict=True):
        V = e.vertices_world
        P = np.stack([V @ right, V @ up], axis=1)
        depth = float(np.mean(V @ forward))
        t = 0.5 if z_hi <= z_lo else (float(ez) - z_lo) / (z_hi - z_lo)
        colour = C.hex_colour(C.ramp(C.ORDER_STOPS, 0.15 + 0.8 * t))
        shapes.append((depth, hull_2d(P), colour, e.id))
    cx, cy, cz = design.site.stock_center
    sx, sy = design.site.stock_size
    stock = np.array(
        [
            [cx - sx / 2, cy - sy / 2, cz],
            [cx + sx / 2, cy - sy / 2, cz],
            [cx + sx / 2, cy + sy / 2, cz],
            [cx - sx / 2, cy + sy / 2, cz],
        ]
    )
    stock_2d = np.stack([stock @ right, stock @ up], axis=1)
    every = np.concatenate([stock_2d, *[s[1] for s in shapes]]) if shapes else stock_2d
    lo, hi = every.min(axis=0), every.max(axis=0)
    span = np.maximum(hi - lo, 1e-6)
    scale = (WIDTH - 2 * MARGIN) / span[0]
    height = span[1] * scale + 2 * MARGIN

    def path(P: Array) -> str:
        xs = (P[:, 0] - lo[0]) * scale + MARGIN
        ys = height - ((P[:, 1] - lo[1]) * scale + MARGIN)
        return "M" + "L".join(f"{x:.1f},{y:.1f}" for x, y in zip(xs, ys, strict=True)) + "Z"

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {WIDTH:.0f} {height:.0f}" '
        f'width="{WIDTH:.0f}" height="{height:.0f}" role="img" '
        f'aria-label="{escape(title or design.name)}: {len(design.elements)} elements">',
        f"<title>{escape(title or design.name)}</title>",
        f'<path d="{path(stock_2d)}" fill="{C.hex_colour(C.STOCK)}" fill-opacity="0.6"/>',
    ]
    for _depth, P, colour, eid in sorted(shapes, key=lambda s: -s[0]):
        out.append(
            f'<path d="{path(P)}" fill="{colour}" stroke="#1b1f2a" stroke-width="0.4" '
            f'stroke-opacity="0.6" data-element="{escape(eid)}"><title>{escape(eid)}</title></path>'
        )
    out.append("</svg>")
    return "\n".join(out)
