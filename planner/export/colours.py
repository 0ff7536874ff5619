"""Colours shared by the report's pictures and the glTF export (Fig. 4 of the paper).

Parts are coloured by their place in the sequence, dark first and light last, on one
perceptually uniform ramp, so the pictures of a report and the parts of an animation agree.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Dark → light ramp of the sequence (viridis: perceptually uniform, legible in greyscale).
ORDER_CMAP = "viridis"
#: Parts that the plan does not place: a translucent red, so the gap reads as a problem.
NOT_PLACED_RGBA = (0.86, 0.20, 0.18, 0.35)
#: Parts not yet placed at a stage of a picture: faint grey outlines.
PENDING_RGBA = (0.75, 0.75, 0.75, 0.12)
#: Robots by role: a crane-yellow and a steel blue.
ROBOT_RGBA = {"crane": (0.95, 0.65, 0.10, 1.0), "mobile": (0.30, 0.45, 0.65, 1.0)}


def order_colours(n: int) -> Array:
    """(n, 4) RGBA colours of the parts placed 0 … n-1: dark first, light last."""
    from matplotlib import colormaps

    if n <= 0:
        return np.zeros((0, 4))
    # Stop short of the ramp's palest end so the last parts stay visible on white paper.
    return np.asarray(colormaps[ORDER_CMAP](np.linspace(0.0, 0.92, n)), dtype=float)
