"""The smooth collision features are conservative against exact coal distances (property tests)."""

from __future__ import annotations

import functools

import casadi as ca
import coal
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.nlp import features as ft
from planner.nlp.instance import box_polytope, pad_planes

K = 40.0


@functools.cache
def _clearance_fn() -> ca.Function:
    a, b = ca.SX.sym("a", 3), ca.SX.sym("b", 3)
    P = ca.SX.sym("P", 8, 4)
    bias = ca.SX.sym("bias")
    return ca.Function("cl", [a, b, P, bias], [ft.capsule_clearance(a, b, P, K, bias)])


def _coal_distance(a: np.ndarray, b: np.ndarray, radius: float, box: np.ndarray) -> float:
    """Exact distance between a capsule (a–b, radius) and an axis-aligned box (2, 3)."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    z = axis / length if length > 1e-9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(z, [1.0, 0, 0]) if abs(z[0]) < 0.9 else np.cross(z, [0, 1.0, 0])
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    cap = coal.CollisionObject(coal.Capsule(radius, length), coal.Transform3s(R, (a + b) / 2))
    T = coal.Transform3s(np.eye(3), box.mean(axis=0))
    ob = coal.CollisionObject(coal.Box(*(box[1] - box[0])), T)
    res = coal.DistanceResult()
    coal.distance(cap, ob, coal.DistanceRequest(), res)
    return float(res.min_distance)


vec = st.tuples(*[st.floats(-3, 3)] * 3).map(np.array)


@settings(max_examples=150, deadline=None)
@given(a=vec, d=vec, radius=st.floats(0.01, 0.5), lo=vec, size=st.tuples(*[st.floats(0.05, 2)] * 3))
def test_capsule_clearance_never_overestimates(a, d, radius, lo, size) -> None:
    """clearance - r <= exact distance: a capsule the NLP keeps clear is clear."""
    box = np.stack([lo, lo + np.array(size)])
    poly = box_polytope("b", box)
    P, bias = pad_planes(poly.planes, 8, K)
    b = a + 0.5 * d
    value = float(_clearance_fn()(a, b, P, bias)) - radius
    exact = _coal_distance(a, b, radius, box)
    if exact < -1e100:
        # coal gives -DBL_MAX when its penetration depth fails (EPA): the shapes overlap, so
        # all that can be asked of the bound is that it does not call them apart.
        assert value <= 1e-6
        return
    assert value <= exact + 1e-6


@settings(max_examples=100, deadline=None)
@given(x=st.floats(-5, 5), y=st.floats(-5, 5))
def test_smooth_min_is_below_min(x: float, y: float) -> None:
    v = float(ft.smooth_min2(ca.DM(x), ca.DM(y), K))
    assert v <= min(x, y) + 1e-12
    assert v >= min(x, y) - np.log(2) / K - 1e-12


@settings(max_examples=100, deadline=None)
@given(values=st.lists(st.floats(-3, 3), min_size=1, max_size=10))
def test_smooth_max_with_bias_is_below_max(values: list[float]) -> None:
    v = np.array(values).reshape(-1, 1)
    s = float(ft.smooth_max(ca.DM(v), K, np.log(len(values)) / K))
    assert s <= max(values) + 1e-12
    assert s >= max(values) - np.log(len(values)) / K - 1e-12


@settings(max_examples=60, deadline=None)
@given(c1=vec, c2=vec, s1=st.floats(0.1, 1.0), s2=st.floats(0.1, 1.0))
def test_a_separating_plane_certifies_the_gap(c1, c2, s1, s2) -> None:
    """If (w, c) with |w| <= 1 separates the vertex sets by the margin, coal agrees."""
    A = box_polytope("a", np.stack([c1 - s1 / 2, c1 + s1 / 2]))
    B = box_polytope("b", np.stack([c2 - s2 / 2, c2 + s2 / 2]))
    w = c1 - c2
    if np.linalg.norm(w) < 1e-6:
        return
    w = w / np.linalg.norm(w)
    margin = 0.02
    c = 0.5 * (np.max(B.vertices @ w) + np.min(A.vertices @ w))
    rows = np.asarray(
        ft.separating_plane(ca.DM(w), c, ca.DM(A.vertices.T), ca.DM(B.vertices.T), margin / 2)
    )
    if rows.min() < 0:
        return  # this plane does not separate them: nothing certified
    oa = coal.CollisionObject(coal.Box(s1, s1, s1), coal.Transform3s(np.eye(3), c1))
    ob = coal.CollisionObject(coal.Box(s2, s2, s2), coal.Transform3s(np.eye(3), c2))
    res = coal.DistanceResult()
    coal.distance(oa, ob, coal.DistanceRequest(), res)
    assert res.min_distance >= margin - 1e-9


@settings(max_examples=50, deadline=None)
@given(axis=vec, angle=st.floats(-3.0, 3.0))
def test_rotation_error_vanishes_only_at_equal(axis, angle) -> None:
    if np.linalg.norm(axis) < 1e-3:
        return
    k = axis / np.linalg.norm(axis)
    K_ = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    R = np.eye(3) + np.sin(angle) * K_ + (1 - np.cos(angle)) * K_ @ K_
    vee, trace = ft.rotation_error(ca.DM(np.eye(3)), ca.DM(R))
    vee = np.asarray(vee).ravel()
    assert np.linalg.norm(vee) == np.linalg.norm(vee)  # finite
    # |vee| = sin|angle|; with trace >= 1 (|angle| <= 90°) it is zero only at angle 0.
    np.testing.assert_allclose(np.linalg.norm(vee), abs(np.sin(angle)), atol=1e-9)
    assert (float(trace) >= 1.0) == (abs(angle) <= np.pi / 2 + 1e-9)


@settings(max_examples=80, deadline=None)
@given(x=st.floats(-3, 4))
def test_soft_clamp_stays_in_unit_interval(x: float) -> None:
    v = float(ft.soft_clamp01(ca.DM(x)))
    assert -1e-9 <= v <= 1 + 1e-9
    if 0.3 <= x <= 0.7:
        assert abs(v - x) < 1e-3
