"""Symbolic features of the NLPs: poses, smooth signed distances, and the predicates of Table I.

Collision formulation (§III-A g_path, chosen for speed and safety):

* A robot is a set of capsules that contain its shapes (:mod:`planner.robots.shapes`); an
  obstacle or element is a convex polytope ``{x : n_i · x <= d_i}`` (its hull). The distance of
  a capsule (segment a–b, radius r) to a polytope is at least ``max_i min(n_i·a - d_i,
  n_i·b - d_i)``: every half-space contains the polytope, and a segment's distance to a
  half-space is that of its nearer end. The constraint "that value ≥ r + margin" is therefore
  *conservative*: when it holds, the capsule is clear. The max and the min are replaced by a
  log-sum-exp of sharpness k whose bias is subtracted (``smooth_max``), so the smooth value
  never exceeds the exact bound: the approximation only ever adds clearance.
* A carried element against an obstacle (two polytopes) uses a separating plane per pair as
  decision variables, ``(w, c)`` with ``|w| <= 1``: the element's vertices on one side by half
  the margin, the obstacle's on the other. This is exact for convex pairs (they are disjoint iff
  such a plane exists) and smooth (bilinear), with 4 variables per pair.

The numbers these bounds see are checked exactly by coal on every solution (the bounds do it).
"""

from __future__ import annotations

from typing import Any

import casadi as ca

#: A rigid transform as (R (3, 3), p (3, 1)) CasADi expressions.
Pose = tuple[Any, Any]


def compose(a: Pose, b: Pose) -> Pose:
    """T_a · T_b."""
    return a[0] @ b[0], a[1] + a[0] @ b[1]


def inverse(a: Pose) -> Pose:
    """T_a⁻¹."""
    Rt = a[0].T
    return Rt, -(Rt @ a[1])


def to_local(a: Pose, p: Any) -> Any:
    """Points ``p`` (3, n) in the world expressed in the frame of pose ``a``."""
    return a[0].T @ (p - ca.repmat(a[1], 1, p.shape[1]))


def to_world(a: Pose, p: Any) -> Any:
    """Points ``p`` (3, n) in the frame of pose ``a`` expressed in the world."""
    return a[0] @ p + ca.repmat(a[1], 1, p.shape[1])


def plane_values(planes: Any, p: Any) -> Any:
    """(F, n) signed plane distances ``n_i · p_j - d_i`` of points ``p`` (3, n); planes (F, 4)."""
    return planes[:, :3] @ p - ca.repmat(planes[:, 3], 1, p.shape[1])


def smooth_max(values: Any, k: float, bias: Any) -> Any:
    """Log-sum-exp smooth maximum over the rows of ``values`` (F, n), minus ``bias``.

    ``bias = ln(F_used) / k`` makes the result a lower bound of the exact maximum (padding
    rows with very negative values do not count).
    """
    return (
        ca.vertcat(*[ca.logsumexp(k * values[:, j]) / k for j in range(values.shape[1])]).T - bias
    )


def smooth_min2(x: Any, y: Any, k: float) -> Any:
    """Elementwise smooth minimum of two expressions, never above the exact minimum."""
    m = ca.fmin(x, y)
    return m - ca.log(ca.exp(-k * (x - m)) + ca.exp(-k * (y - m))) / k


def capsule_clearance(a: Any, b: Any, planes: Any, k: float, bias: Any) -> Any:
    """Lower bound on the distance from segment a–b (3, 1 each) to the polytope ``planes``."""
    va = plane_values(planes, a)
    vb = plane_values(planes, b)
    return smooth_max(smooth_min2(va, vb, k), k, bias)


def rotation_error(Ra: Any, Rb: Any) -> tuple[Any, Any]:
    """(3,) vee of the skew part of Raᵀ Rb (zero when equal), and trace(Raᵀ Rb) (3 when equal).

    The vee vanishes at 0 and at 180°; a constraint ``trace >= 1`` (angle ≤ 90°) keeps the
    equality ``vee = 0`` at the right one without over-determining it (3 equations, not 9).
    """
    E = Ra.T @ Rb
    vee = 0.5 * ca.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1])
    return vee, ca.trace(E)


def separating_plane(w: Any, c: Any, inside: Any, outside: Any, half_margin: float) -> Any:
    """Constraints (all ≥ 0) that plane ``w·x = c`` separates point sets (3, n) and (3, m).

    ``inside`` lies on the positive side by ``half_margin``, ``outside`` on the negative side;
    together with ``|w|² <= 1`` the sets are at least ``2 · half_margin`` apart.
    """
    pos = w.T @ inside - c - half_margin
    neg = c - w.T @ outside - half_margin
    return ca.horzcat(pos, neg).T


def soft_clamp01(x: Any, k: float = 20.0) -> Any:
    """A smooth clamp of ``x`` to [0, 1] (softplus corners of width ~1/k)."""
    return x + _softplus(-x, k) - _softplus(x - 1.0, k)


def _softplus(x: Any, k: float) -> Any:
    # log(1 + exp(k x)) / k, written so that it never overflows.
    return (ca.fmax(k * x, 0.0) + ca.log(1.0 + ca.exp(-ca.fabs(k * x)))) / k


def point_segment_distance_sq(p: Any, a: Any, b: Any) -> Any:
    """Squared distance from point ``p`` to (a point near its foot on) segment a–b (all (3, 1)).

    The foot's parameter is clamped smoothly, so the rows built on it have continuous
    curvature; near the segment's ends it may be a few percent off the exact distance, which
    the exact check by coal absorbs.
    """
    ab = b - a
    t = soft_clamp01(ca.dot(p - a, ab) / ca.fmax(ca.dot(ab, ab), 1e-12))
    d = p - (a + t * ab)
    return ca.dot(d, d)
