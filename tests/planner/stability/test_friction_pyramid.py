"""The friction pyramid's facets (§IV-C): a block on a slope, against the exact bounds.

The pyramid of N facets is inscribed in the cone of friction μ: its edges lie on the cone, at
angles θ_k = 2πk/N of the contact's tangent frame (u, v). In a tangent direction φ it allows a
friction ratio of μ·cos(π/N) / cos(φ - m), where m is the mid-angle of the facet that contains
φ: μ along an edge, μ·cos(π/N) across a facet's middle. A block on a slope of angle α whose
uphill direction has angle φ in the frame stands iff tan α is below that ratio (it is wide and
flat, so it slides long before it tips). With N = 4 the least ratio is μ/√2, with N = 8
μ·cos(π/8).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from planner.config import StabilityConfig
from planner.stability import StaticsModel

MU = 0.6


def _allowed(mu: float, facets: int, phi: float) -> float:
    """The pyramid's friction ratio in tangent direction ``phi`` (rad)."""
    half = math.pi / facets
    mid = (math.floor(phi / (2 * half)) * 2 + 1) * half  # the mid-angle of phi's facet
    return mu * math.cos(half) / math.cos(phi - mid)


def _slope(build, alpha: float, beta: float):
    """A fixed slab and a 0.8 × 0.8 × 0.2 m block on it, both tilted by ``alpha`` about the
    horizontal axis at azimuth ``beta`` + 90°, so the slope falls towards azimuth ``beta``."""
    axis = [-math.sin(beta), math.cos(beta), 0.0]
    R = trimesh.transformations.rotation_matrix(alpha, axis)
    up = trimesh.transformations.translation_matrix([0, 0, 3.0])
    base = trimesh.creation.box(extents=[2.4, 2.4, 1.0])
    base.apply_translation([0, 0, -0.5])
    top = trimesh.creation.box(extents=[0.8, 0.8, 0.2])
    top.apply_translation([0, 0, 0.1])
    for m in (base, top):
        m.apply_transform(up @ R)
    name = f"slope_{alpha:.6f}_{beta:.6f}".replace(".", "_")
    return build(name, {"base": base, "top": top}, supports=("base",), friction=MU)


def _phi(model: StaticsModel) -> float:
    """The angle in the contact's tangent frame of the friction that holds the block: up the
    slope, i.e. against gravity's tangential part."""
    (k,) = np.flatnonzero(model.geom.vertex_contact == 0)[:1]
    n, u, v = model.geom.vertex_frame[k]
    up = np.array([0.0, 0.0, 1.0])
    t = up - (up @ n) * n
    return math.atan2(float(t @ v), float(t @ u)) % (2 * math.pi)


def _stands(build, alpha: float, beta: float, facets: int) -> tuple[bool, float]:
    d = _slope(build, alpha, beta)
    model = StaticsModel.build(d, StabilityConfig(friction_facets=facets))
    return model.evaluate(frozenset({"base", "top"})).stable, _phi(model)


def _beta_for(build, phi_target: float, period: float) -> float:
    """The slope's azimuth that puts its uphill direction at ``phi_target`` (mod ``period``)
    in the contact frame; the frame's tangents turn with the normal, so search."""
    best, err = 0.0, math.inf
    for beta in np.linspace(0.0, math.pi / 2, 91):
        d = _slope(build, 0.3, float(beta))
        phi = _phi(StaticsModel.build(d))
        e = abs((phi - phi_target + period / 2) % period - period / 2)
        if e < err:
            best, err = float(beta), e
    return best


def test_default_is_eight_facets() -> None:
    """The default pyramid has 8 facets: within 8 % of the cone in every direction."""
    assert StabilityConfig().friction_facets == 8


def test_eight_facets_hold_a_slope_four_do_not(build) -> None:
    """Across a 4-facet pyramid's facet (φ = 45°) the 4 facets allow μ/√2 and the 8 facets μ
    (an edge); a slope between atan(μ/√2) and atan(μ·cos π/8) stands with 8, not with 4."""
    beta = _beta_for(build, math.pi / 4, math.pi / 2)
    lo, hi = math.atan(MU / math.sqrt(2)), math.atan(MU * math.cos(math.pi / 8))
    alpha = (lo + hi) / 2
    eight, phi = _stands(build, alpha, beta, 8)
    four, _ = _stands(build, alpha, beta, 4)
    assert _allowed(MU, 4, phi) < math.tan(alpha) < _allowed(MU, 8, phi)
    assert eight and not four


@pytest.mark.parametrize(
    ("facets", "phi_target", "period"),
    [(4, math.pi / 4, math.pi / 2), (8, math.pi / 8, math.pi / 4), (8, math.pi / 4, math.pi / 2)],
)
def test_slope_limit_is_exact(build, facets: int, phi_target: float, period: float) -> None:
    """Both sides of the exact bound: 3 % below the allowed ratio the block stands, 3 % above
    it slides. At φ = 22.5° the 8 facets' limit is their least, μ·cos(π/8)."""
    beta = _beta_for(build, phi_target, period)
    for factor, expected in ((0.97, True), (1.03, False)):
        # φ moves a little with α: solve tan α = factor · ratio(φ(α)) by fixed point.
        alpha = math.atan(MU * 0.8)
        for _ in range(4):
            _, phi = _stands(build, alpha, beta, facets)
            alpha = math.atan(factor * _allowed(MU, facets, phi))
        stands, phi = _stands(build, alpha, beta, facets)
        ratio = _allowed(MU, facets, phi)
        assert math.tan(alpha) == pytest.approx(factor * ratio, rel=5e-3)
        assert stands is expected, (facets, math.degrees(phi), math.tan(alpha), ratio)
    if facets == 8 and phi_target == math.pi / 8:
        assert ratio == pytest.approx(MU * math.cos(math.pi / 8), rel=1e-3)
