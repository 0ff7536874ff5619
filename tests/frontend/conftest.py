"""Fixtures of the review's tests: a small real design and its fleet."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from helpers import box

from planner import Design, load_design
from planner.robots.fleet import Fleet, load_fleet

HERE = Path(__file__).resolve().parent
# frontend_helpers is imported by name.
sys.path.insert(0, str(HERE))


@pytest.fixture
def wall_design(make_bundle: Callable[..., Path]) -> Design:
    """Three 1 × 0.4 × 0.5 m blocks: two on the ground, one bridging them."""
    meshes = {
        "left": box((1.0, 0.4, 0.5), (0.0, 0.0, 0.25)),
        "right": box((1.0, 0.4, 0.5), (1.0, 0.0, 0.25)),
        "top": box((1.0, 0.4, 0.5), (0.5, 0.0, 0.75)),
    }
    return load_design(make_bundle(meshes))


@pytest.fixture
def wall_fleet(wall_design: Design) -> Fleet:
    """The default fleet resolved for the three-block wall."""
    return load_fleet(wall_design)
