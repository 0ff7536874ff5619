"""Pictures of the structure at stages of the sequence, coloured by order (paper Fig. 4).

Rendered with matplotlib's 3D axes on the Agg canvas: no display, no GL. All triangles of a
picture go into one ``Poly3DCollection`` so matplotlib sorts them by depth together; each is
shaded by the angle between its normal and a light from above the viewer.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

from planner.design import Design
from planner.export.colours import NOT_PLACED_RGBA, PENDING_RGBA, order_colours
from planner.plan import Plan

Array = NDArray[np.float64]

#: Stages drawn, as shares of the placed parts (the last one is the whole plan).
STAGES = (0.25, 0.5, 0.75, 1.0)
#: Camera of every picture: a three-quarter view from above, as an architect's axonometry.
ELEVATION_DEG = 28.0
AZIMUTH_DEG = -58.0
#: Direction the light comes from (world, z up): over the viewer's left shoulder.
LIGHT = np.array([-0.4, -0.7, 0.85])


@dataclass(frozen=True)
class Stage:
    """One picture: how many parts stand, its caption, the PNG."""

    placed: int
    caption: str
    png: bytes


def _triangles(design: Design) -> tuple[Array, NDArray[np.int64]]:
    """(n_tri, 3, 3) world triangles of every element and (n_tri,) the element's index."""
    tris, owner = [], []
    for i, e in enumerate(design.elements):
        tris.append(e.vertices_world[e.faces])
        owner.append(np.full(len(e.faces), i))
    if not tris:
        return np.zeros((0, 3, 3)), np.zeros(0, dtype=np.int64)
    return np.concatenate(tris), np.concatenate(owner)


def _shade(tris: Array, rgba: Array) -> Array:
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    light = LIGHT / np.linalg.norm(LIGHT)
    k = 0.45 + 0.55 * np.abs(n @ light)  # two-sided: thin shells are seen from both sides
    out = rgba.copy()
    out[:, :3] *= k[:, None]
    return out


def render_stage(
    design: Design,
    order: dict[str, int],
    placed: int,
    *,
    failed: frozenset[str] = frozenset(),
    size_px: tuple[int, int] = (1200, 900),
    dpi: int = 150,
) -> bytes:
    """PNG of the structure after ``placed`` parts: ``order`` maps a part to its rank in the
    sequence (0 … n-1); placed parts are coloured by it (dark first), parts still to come are
    faint grey, parts the plan does not place (``failed``) red."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d import Axes3D
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tris, owner = _triangles(design)
    colours = order_colours(max(len(order), 1))
    rgba = np.empty((len(design.elements), 4))
    for i, e in enumerate(design.elements):
        k = order.get(e.id)
        if k is not None and k < placed:
            rgba[i] = colours[k]
        elif e.id in failed and placed >= len(order):
            rgba[i] = NOT_PLACED_RGBA
        else:
            rgba[i] = PENDING_RGBA
    face_rgba = _shade(tris, rgba[owner]) if len(tris) else np.zeros((0, 4))

    fig = Figure(figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = cast("Axes3D", fig.add_axes((0.0, 0.0, 1.0, 1.0), projection="3d"))
    if len(tris):
        ax.add_collection3d(
            Poly3DCollection(tris, facecolors=face_rgba, edgecolors="none", linewidths=0)
        )
    lo, hi = design.bbox if design.elements else (np.zeros(3), np.ones(3))
    centre, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-3)
    span = np.maximum(hi - lo, 1e-3)
    ax.set_xlim(centre[0] - span[0] / 2, centre[0] + span[0] / 2)
    ax.set_ylim(centre[1] - span[1] / 2, centre[1] + span[1] / 2)
    ax.set_zlim(lo[2], lo[2] + max(span[2], 0.05 * half))
    ax.set_box_aspect((float(span[0]), float(span[1]), float(max(span[2], 0.05 * half))), zoom=1.15)
    ax.view_init(elev=ELEVATION_DEG, azim=AZIMUTH_DEG)
    ax.set_axis_off()
    fig.set_facecolor("white")
    canvas.draw()
    return _png(np.asarray(canvas.buffer_rgba())[:, :, :3])


def _png(rgb: NDArray[np.uint8], pad_px: int = 12) -> bytes:
    """PNG of the picture cropped to what is drawn (3D axes leave wide white margins)."""
    from PIL import Image

    drawn = np.argwhere(np.any(rgb < 250, axis=2))
    if len(drawn):
        (y0, x0), (y1, x1) = drawn.min(axis=0), drawn.max(axis=0)
        h, w = rgb.shape[:2]
        rgb = rgb[
            max(y0 - pad_px, 0) : min(y1 + pad_px, h), max(x0 - pad_px, 0) : min(x1 + pad_px, w)
        ]
    out = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb)).save(out, format="PNG", compress_level=6)
    return out.getvalue()


def stages(plan: Plan, design: Design, shares: tuple[float, ...] = STAGES) -> list[Stage]:
    """The pictures of the report: the structure after each share of the placed parts."""
    # The rank in the sequence (steps are in order; their numbers need not be 0 … n-1).
    order = {s.element: k for k, s in enumerate(sorted(plan.steps, key=lambda s: s.order))}
    failed = frozenset(f.element for f in plan.summary.failures)
    n = len(plan.steps)
    if n == 0:
        png = render_stage(design, order, 0, failed=failed)
        return [Stage(0, "The design: no part is placed yet", png)]
    counts = sorted({max(1, int(share * n + 0.5)) for share in shares})
    out = []
    for k in counts:
        caption = f"After {k} of {n} placed parts ({100 * k / n:.0f} %)"
        if k == n and failed:
            caption += f"; {len(failed)} not placed in red"
        out.append(Stage(k, caption, render_stage(design, order, k, failed=failed)))
    return out
