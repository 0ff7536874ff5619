"""The restart samples of the mobile robot's base (planner.bounds.restarts): the ring of its
tool's reach around the target, clear of placed elements, and the paper's square."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from helpers import box, bundle

from planner import load_design
from planner.bounds.restarts import BaseSampler, tool_ring
from planner.config import RestartConfig
from planner.design import Design
from planner.nlp.workspace import Workspace
from planner.problem import make_problem
from planner.run import plan_design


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


def _frame(tmp_path: Path) -> Design:
    """An engineers' small test frame: two foundation blocks (declared supports), a post on
    each and a lintel across; small enough that the mobile robot placing a post can stand on
    the stock area beside it."""
    meshes = {
        "s1": box((0.5, 0.5, 0.3), (-0.6, 0, 0.15)),
        "s2": box((0.5, 0.5, 0.3), (0.6, 0, 0.15)),
        "p1": box((0.3, 0.3, 1.0), (-0.6, 0, 0.8)),
        "p2": box((0.3, 0.3, 1.0), (0.6, 0, 0.8)),
        "lintel": box((1.6, 0.3, 0.3), (0, 0, 1.45)),
    }
    elements = [
        {"id": eid, "mesh": f"meshes/{eid}.obj", **({"support": True} if eid[0] == "s" else {})}
        for eid in meshes
    ]
    path = tmp_path / "frame.zip"
    path.write_bytes(bundle(meshes, elements, name="frame", material="stone"))
    return load_design(path)


def test_a_solution_that_leaves_the_mobile_robot_on_the_stock_area_is_refused(
    tmp_path: Path,
) -> None:
    design = _frame(tmp_path)
    problem = make_problem(design, ["p2"], ["s1", "s2"])
    sampler = BaseSampler(problem, RestartConfig(), design.element("p2").com_world[:2])
    mobile = problem.fleet.mobile
    ix, iy = mobile.base_joints() or (0, 1)
    q = {r.name: np.tile(r.home, (3, 1)) for r in problem.fleet.robots}
    cx, cy, _ = design.site.stock_center
    q[mobile.name][-1, [ix, iy]] = (cx, cy)
    assert sampler.leaves_stock_blocked(q)
    q[mobile.name][-1, [ix, iy]] = design.element("p2").com_world[:2] - (0.0, 2.5)
    assert not sampler.leaves_stock_blocked(q)


def test_the_frame_is_placed_whole(tmp_path: Path) -> None:
    # Without the stock area kept free, the mobile robot placed s2 standing on it, the crane's
    # next pick met its chassis (P_seq: clear_element at the pick) and p2 and the lintel were
    # left unplaced after minutes of restarts.
    design = _frame(tmp_path)
    plan = plan_design(design, {"paths": False, "t_subgoal": 20})
    assert [s.element for s in plan.steps][-1] == "lintel"
    assert len(plan.steps) == 5
