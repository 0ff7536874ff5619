"""Colours: order dark → light (the paper's Fig. 4), ψ green → red, support flagged."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from frontend import _colours as C


def _luma(rgb: C.RGB) -> float:
    r, g, b = rgb
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


@given(st.floats(0, 1), st.floats(0, 1))
def test_later_parts_are_lighter(a: float, b: float) -> None:
    lo, hi = sorted((a, b))
    assert _luma(C.ramp(C.ORDER_STOPS, lo)) <= _luma(C.ramp(C.ORDER_STOPS, hi)) + 1e-9


def test_order_colours_span_the_ramp() -> None:
    colours = C.order_colours({"a": 0, "b": 1, "c": 2})
    assert colours["a"] == C.ORDER_STOPS[0]
    assert colours["c"] == C.ORDER_STOPS[-1]
    # A live plan keeps its scale: the first of 100 parts stays dark as more arrive.
    assert C.order_colours({"a": 0, "b": 1}, total=100)["b"] != C.ORDER_STOPS[-1]


def test_psi_colours_rank_and_flag_support() -> None:
    colours = C.psi_colours(
        {"low": -3.0, "high": 0.0, "none": None, "held": -1.0},
        {"held": True},
    )
    assert colours["low"] == C.PSI_STOPS[0]
    assert colours["high"] == C.PSI_STOPS[-1]
    assert colours["none"] == C.NO_PSI
    assert colours["held"] == C.NEEDS_SUPPORT
    assert C.hex_colour((255, 0, 16)) == "#ff0010"
