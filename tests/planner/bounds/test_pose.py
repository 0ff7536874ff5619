"""P_pose on the pavilion where a hull's faces alone made it fail (the mobile robot's mast)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import planner
from planner.bounds import pose_bound
from planner.config import PlannerConfig
from planner.deadline import Deadline
from planner.problem import make_problem

PAVILION = Path(__file__).resolve().parents[3] / "samples" / "pavilion-376.zip"


@pytest.fixture(scope="module")
def pavilion():
    if not PAVILION.exists():
        pytest.skip("the committed pavilion sample is missing")
    return planner.load_design(PAVILION)


@pytest.mark.slow  # the pavilion loaded and probed: 5 s
def test_a_support_beside_a_placed_neighbour_is_placed(pavilion) -> None:
    """seg-004 stands on the ground; with seg-010 placed beside it the only free faces slope,
    so the mobile robot reaches in from the side with its mast a hand's breadth from the
    cassette. The NLP bounds a capsule by "both ends outside one plane": with the hull's
    faces only, no plane has the mast's ends (one under the ground) outside, and every attempt
    failed; the world-axis supporting planes of :attr:`Hull.support` separate them."""
    problem = make_problem(pavilion, ["seg-004"], ["seg-010"])
    r = pose_bound(problem, PlannerConfig(), Deadline.after(60))
    assert r.feasible, r.reason
    hull = problem.scene.hulls["seg-004"]
    problem.scene.hulls["seg-004"] = replace(hull, support=np.zeros((0, 4)))
    try:
        problem = make_problem(pavilion, ["seg-004"], ["seg-010"], scene=problem.scene)
        without = pose_bound(problem, PlannerConfig(), Deadline.after(60))
    finally:
        problem.scene.hulls["seg-004"] = hull
    assert not without.feasible and "seg-004" in without.reason
