"""The restart samples of the mobile robot's base (planner.bounds.restarts): the ring of its
tool's reach around the target, clear of placed elements, and the paper's square."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from planner.bounds.restarts import BaseSampler, tool_ring
from planner.config import RestartConfig
from planner.design import Design
from planner.nlp.workspace import Workspace
from planner.problem import make_problem


def test_the_tool_ring_bounds_the_reach_of_other_configurations(
    stack: Design, stack_workspace: Workspace
) -> None:
    mobile = stack_workspace.fleet.mobile
    r0, r1 = tool_ring(mobile)
    assert 0.0 < r0 < r1
    assert tool_ring(mobile) == (r0, r1)  # seeded: the same ring each time
    ix, iy = mobile.base_joints() or (0, 1)
    rng = np.random.default_rng(7)
    dist = []
    for _ in range(300):
        q = rng.uniform(mobile.lower, mobile.upper)
        base = mobile.kinematics.body_poses(q)[max(ix, iy) + 1][:2, 3]
        dist.append(float(np.linalg.norm(mobile.tool_pose(q)[:2, 3] - base)))
    # another sample of configurations: none reaches farther (but for the sampling's few mm:
    # r_max is the largest of a sample, not the polished extreme), and some reach nearly as far
    assert max(dist) <= r1 + 0.01
    assert max(dist) > 0.9 * r1
    assert np.mean(np.array(dist) < r0) < 0.15


def test_ring_samples_lie_in_reach_and_off_the_placed_elements(
    stack: Design, stack_workspace: Workspace
) -> None:
    problem = make_problem(stack, ["t0"], ["b0", "b1", "b2"], workspace=stack_workspace)
    target = stack.element("t0").com_world[:2]
    config = RestartConfig()
    sampler = BaseSampler(problem, config, target)
    r0, r1 = tool_ring(problem.fleet.mobile)
    # the default fleet's 1.2 x 1.0 m chassis: half its diagonal, from its shapes
    assert sampler.radius == pytest.approx(math.hypot(0.6, 0.5), abs=0.01)
    rng = np.random.default_rng(0)
    xy = np.array([sampler.draw(rng) for _ in range(400)])
    r = np.linalg.norm(xy - target, axis=1)
    assert np.all(r >= r0 - 1e-9) and np.all(r <= r1 + 1e-9)
    # all around the target (uniform in angle): every quadrant gets its share
    angle = np.arctan2(xy[:, 1] - target[1], xy[:, 0] - target[0])
    counts = np.histogram(angle, bins=4, range=(-np.pi, np.pi))[0]
    assert counts.min() > 40
    # no chassis disc on a block standing on the ground
    for eid in ("b0", "b1", "b2"):
        lo, hi = problem.scene.element_box(eid)[:, :2]
        gap = np.maximum(0.0, np.maximum(lo - xy, xy - hi))
        assert np.all(np.hypot(gap[:, 0], gap[:, 1]) >= sampler.radius)
    # the same draws from the same seed (a bound answers the same for the same inputs)
    again = BaseSampler(problem, config, target)
    np.testing.assert_array_equal(again.draw(np.random.default_rng(0)), xy[0])


def test_square_samples_fill_the_papers_square(stack: Design, stack_workspace: Workspace) -> None:
    problem = make_problem(stack, ["t0"], ["b0", "b1", "b2"], workspace=stack_workspace)
    target = stack.element("t0").com_world[:2]
    config = replace(RestartConfig(), sample_region="square", sample_half_width=2.0)
    sampler = BaseSampler(problem, config, target)
    rng = np.random.default_rng(1)
    xy = np.array([sampler.draw(rng) for _ in range(400)])
    assert np.all(np.abs(xy - target) <= 2.0)
    # the corners are sampled too: the square, not a disc
    assert np.any(np.all(np.abs(xy - target) > 1.5, axis=1))
