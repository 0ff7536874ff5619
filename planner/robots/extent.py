"""The lengths of a design that a robot file may refer to (``DesignRef``, paper §V-B sizing).

The robots must make the job physical: the crane reaches every target and the stock area, the
mobile robot's lift reaches the highest element. A robot file states its sizes relative to
these lengths, so one file fits designs of any size.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from planner.design import Design


@dataclass(frozen=True)
class DesignExtent:
    """The lengths named in :data:`planner.robots.schema.REFS`, in metres.

    Attributes:
        x_min, x_max, y_min, y_max: horizontal bounds of the elements and the stock area.
        center_x, center_y: middle of those bounds.
        ground_z: ground height.
        top_z: the design's highest point.
        height: ``top_z - ground_z``.
        element_height: largest vertical extent of one element at its target pose.
        element_size: largest extent of one element along any world axis.
        clear_z: ``top_z + element_height``.
        stock_x, stock_y, stock_z: centre of the stock area's floor.
        span: larger horizontal extent of the bounds.
    """

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    center_x: float
    center_y: float
    ground_z: float
    top_z: float
    height: float
    element_height: float
    element_size: float
    clear_z: float
    stock_x: float
    stock_y: float
    stock_z: float
    span: float

    @classmethod
    def of(cls, design: Design) -> DesignExtent:
        """The extent of a design and its stock area."""
        site = design.site
        lo, hi = design.bbox
        half = np.asarray(site.stock_size, dtype=float) / 2
        sc = np.asarray(site.stock_center, dtype=float)
        x_min = min(float(lo[0]), float(sc[0] - half[0]))
        x_max = max(float(hi[0]), float(sc[0] + half[0]))
        y_min = min(float(lo[1]), float(sc[1] - half[1]))
        y_max = max(float(hi[1]), float(sc[1] + half[1]))
        sizes = np.stack([np.ptp(e.aabb_world, axis=0) for e in design.elements])
        element_height = float(sizes[:, 2].max())
        top_z = float(hi[2])
        return cls(
            x_min=x_min,
            x_max=x_max,
            y_min=y_min,
            y_max=y_max,
            center_x=(x_min + x_max) / 2,
            center_y=(y_min + y_max) / 2,
            ground_z=float(site.ground_z),
            top_z=top_z,
            height=top_z - float(site.ground_z),
            element_height=element_height,
            element_size=float(sizes.max()),
            clear_z=top_z + element_height,
            stock_x=float(sc[0]),
            stock_y=float(sc[1]),
            stock_z=float(sc[2]),
            span=max(x_max - x_min, y_max - y_min),
        )

    def as_dict(self) -> dict[str, float]:
        """The lengths by ref name."""
        return asdict(self)
