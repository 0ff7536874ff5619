"""The floor route of a folded mobile robot round what stands low (planner.bounds.route)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import trimesh

from planner.bounds.route import CELL, base_route, footprint


def _segment_polygon_distance(a: np.ndarray, b: np.ndarray, P: np.ndarray) -> float:
    """Least distance between segment ab and a convex polygon's boundary (0 if they cross)."""
    from matplotlib.path import Path

    u = np.linspace(0.0, 1.0, 400)[:, None]
    pts = a + u * (b - a)
    if Path(P).contains_points(pts).any():
        return 0.0
    best = np.inf
    for p, q in zip(P, np.roll(P, -1, axis=0), strict=True):
        d = q - p
        t = np.clip(((pts - p) @ d) / (d @ d), 0.0, 1.0)
        best = min(best, float(np.min(np.linalg.norm(pts - (p + t[:, None] * d), axis=1))))
    return best


WALL = np.array([[2.0, -3.0], [3.0, -3.0], [3.0, 3.0], [2.0, 3.0]])


def test_a_route_goes_round_a_wall_in_a_few_straight_legs() -> None:
    start, goal = np.array([0.0, 0.0]), np.array([5.0, 0.5])
    route = base_route(start, goal, [WALL], 0.9)
    assert route is not None
    np.testing.assert_allclose(route[[0, -1]], [start, goal])
    assert 3 <= len(route) <= 5
    for a, b in itertools.pairwise(route):
        assert _segment_polygon_distance(a, b, WALL) >= 0.9 - 1.5 * CELL
    # It goes round the near end of the wall (y = +3), not the far one.
    assert route[:, 1].max() < 3.0 + 0.9 + 2 * CELL
    assert route[:, 1].min() > -1.0


def test_a_clear_line_needs_no_route() -> None:
    assert base_route(np.array([0.0, 5.0]), np.array([5.0, 5.0]), [WALL], 0.9) is None
    assert base_route(np.array([0.0, 0.0]), np.array([5.0, 0.0]), [], 0.9) is None


def test_a_start_inside_a_grown_footprint_leaves_it_the_short_way() -> None:
    start, goal = np.array([1.5, 0.0]), np.array([5.0, 0.0])  # 0.5 m from the wall
    route = base_route(start, goal, [WALL], 0.9)
    assert route is not None
    np.testing.assert_allclose(route[[0, -1]], [start, goal])
    for a, b in itertools.pairwise(route[1:-1]):
        assert _segment_polygon_distance(a, b, WALL) >= 0.9 - 1.5 * CELL


@pytest.mark.parametrize("below", [0.5, 1.5])
def test_the_footprint_is_the_outline_of_the_part_below_a_height(below: float) -> None:
    # A 4 m plank leaning from the ground at x = 0 up to 2 m at x = 4.
    box = trimesh.creation.box(extents=[np.hypot(4.0, 2.0), 0.4, 0.1])
    angle = np.arctan2(2.0, 4.0)
    T = trimesh.transformations.rotation_matrix(-angle, [0, 1, 0])
    T[:3, 3] = [2.0, 0.0, 1.0]
    box.apply_transform(T)
    P = footprint(np.asarray(box.vertices), np.asarray(box.faces), below)
    assert P is not None
    x_low = np.asarray(box.vertices)[:, 0].min()
    assert P[:, 0].min() == pytest.approx(x_low, abs=1e-9)
    # Where the plank's lower face reaches the height (slope 1/2, the face 0.05 m below the
    # axis), measured along x.
    reach = (below + 0.05 / np.cos(angle)) * 2.0
    assert P[:, 0].max() == pytest.approx(reach, abs=0.02)
    assert footprint(np.asarray(box.vertices), np.asarray(box.faces), -1.0) is None
