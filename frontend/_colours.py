"""Colours of the review: elements by construction order (the paper's Fig. 4) or by ψ.

Fig. 4 of the paper draws the parts placed first dark and those placed last light; the ramp
below goes from a dark navy through a steel blue to a light sand, so that the order reads in
greyscale too. ψ is a cost (lower ranks an order higher: ψ_neighbors is minus the number of
placed neighbours), so low ψ is green and high ψ red, normalised over the plan's steps.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

RGB = tuple[int, int, int]

#: Stops of the order ramp, first placed → last placed.
ORDER_STOPS: tuple[RGB, ...] = ((22, 32, 68), (52, 120, 160), (236, 226, 196))
#: Stops of the ψ ramp, lowest (best) → highest.
PSI_STOPS: tuple[RGB, ...] = ((46, 160, 90), (240, 200, 60), (210, 60, 60))

#: Elements not (yet) in the plan, drawn as faint ghosts.
GHOST: RGB = (190, 196, 204)
GHOST_OPACITY = 0.14
#: Parts the running planner may be attempting (live mode).
CANDIDATE: RGB = (255, 110, 0)
CANDIDATE_OPACITY = 0.8
#: Parts the planner set aside (they could not be placed).
SET_ASIDE: RGB = (214, 60, 70)
SET_ASIDE_OPACITY = 0.6
#: The element picked by a click.
SELECTED: RGB = (230, 40, 160)
#: A step whose element needs temporary support, in the ψ view.
NEEDS_SUPPORT: RGB = (150, 40, 190)
#: ψ unknown (the step has none).
NO_PSI: RGB = (150, 150, 150)
#: The stock area's floor.
STOCK: RGB = (196, 160, 110)
#: Robot bodies by role.
ROBOT: Mapping[str, RGB] = {"crane": (240, 180, 20), "mobile": (40, 150, 220)}
ROBOT_DEFAULT: RGB = (120, 120, 120)


def ramp(stops: Sequence[RGB], t: float) -> RGB:
    """Colour at ``t`` ∈ [0, 1] of a piecewise-linear ramp through ``stops``."""
    t = float(min(max(t, 0.0), 1.0))
    if len(stops) == 1:
        return stops[0]
    x = t * (len(stops) - 1)
    i = min(int(x), len(stops) - 2)
    w = x - i
    a, b = np.asarray(stops[i], dtype=float), np.asarray(stops[i + 1], dtype=float)
    c = np.rint((1 - w) * a + w * b).astype(int)
    return int(c[0]), int(c[1]), int(c[2])


def order_colours(order: Mapping[str, int], total: int | None = None) -> dict[str, RGB]:
    """Colour of each planned element by its step index (0 darkest; ``total - 1`` lightest).

    ``total`` fixes the scale (the design's element count, so that a growing live plan keeps
    its colours); by default the plan's own length.
    """
    n = max(total if total is not None else len(order), 1)
    return {e: ramp(ORDER_STOPS, i / max(n - 1, 1)) for e, i in order.items()}


def psi_colours(
    psi: Mapping[str, float | None], needs_support: Mapping[str, bool] | None = None
) -> dict[str, RGB]:
    """Colour of each planned element by ψ after its step; needing support overrides."""
    values = [v for v in psi.values() if v is not None and np.isfinite(v)]
    lo, hi = (min(values), max(values)) if values else (0.0, 0.0)
    out: dict[str, RGB] = {}
    for e, v in psi.items():
        if needs_support and needs_support.get(e):
            out[e] = NEEDS_SUPPORT
        elif v is None or not np.isfinite(v):
            out[e] = NO_PSI
        else:
            out[e] = ramp(PSI_STOPS, 0.5 if hi <= lo else (v - lo) / (hi - lo))
    return out


def hex_colour(rgb: RGB) -> str:
    """``#rrggbb`` of a colour (for legends in markdown)."""
    return "#{:02x}{:02x}{:02x}".format(*rgb)
