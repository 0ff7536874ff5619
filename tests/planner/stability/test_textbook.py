"""Textbook statics with known answers: blocks, arches, a wall with a gap, a cantilever (§IV-C)."""

from __future__ import annotations

import numpy as np
import pytest

from planner.config import StabilityConfig
from planner.stability import StaticsModel

G = 9.81
STONE = 2500.0  # kg/m³, planner.constants.MATERIAL_DENSITY["stone"]


@pytest.fixture(scope="module", params=["piqp", "highs"])
def solver(request: pytest.FixtureRequest) -> str:
    """Both LP backends must give the same verdicts."""
    return str(request.param)


# -- a block on a block ---------------------------------------------------------------------


@pytest.mark.parametrize("offset", [0.2, 0.45, 0.55, 0.8])
def test_block_on_block(build, shapes, solver: str, offset: float) -> None:
    """A 1 × 1 × 0.5 m block on a fixed 1 m cube, shifted by ``offset`` along x.

    Its centre of mass is at x = offset + 0.5 and the support edge at x = 1: it stands iff
    offset ≤ 0.5. When it overhangs, the least tension at the far edge of the contact (lever
    1 - offset) that balances the weight's moment about the support edge (lever offset - 0.5)
    is W (offset - 0.5) / (1 - offset), so ψ_dry = (offset - 0.5) / (1 - offset).
    """
    d = build(
        f"bob{offset}",
        {
            "base": shapes.box([0, 0, 0], [1, 1, 1]),
            "top": shapes.box([offset, 0, 1], [offset + 1, 1, 1.5]),
        },
        supports=("base",),
    )
    model = StaticsModel.build(d, StabilityConfig(lp_solver=solver))  # type: ignore[arg-type]
    r = model.evaluate(frozenset({"base"}), ("top",))
    W = STONE * 0.5 * G
    if offset <= 0.5:
        assert r.stable and r.admissible
        assert r.psi == pytest.approx(0.0, abs=1e-6)
        (f,) = r.forces
        assert f.normal_force == pytest.approx(
            W, rel=1e-6
        )  # the top block's weight, in compression
        return
    assert r.status == "unstable" and not r.admissible
    assert r.failing == ("top",)
    assert r.psi == pytest.approx((offset - 0.5) / (1 - offset), rel=1e-5)
    (f,) = r.forces
    assert f.tension == pytest.approx(W * r.psi, rel=1e-5)
    # Temporary support: a prop under the overhanging end (x = offset + 1) balances the
    # moment about the edge: F (offset + 1 - 1) = W (offset - 0.5).
    s = model.needed_support(frozenset({"base"}), ("top",))
    assert s.needed and s.status == "supported" and s.parts == ("top",)
    total = np.sum([p.force for p in s.supports], axis=0)
    assert total[2] == pytest.approx(W * (offset - 0.5) / offset, rel=1e-4)
    assert all(p.kind == "shore" for p in s.supports)
    assert all(p.point[0] == pytest.approx(offset + 1) for p in s.supports)
    assert model.evaluate(frozenset({"base"}), ("top",), held=s.parts).stable


def test_block_tilts_on_the_ground_when_supports_are_free(build, shapes) -> None:
    """With ``fix_supports=False`` an element on the ground bears on it and can be overloaded."""
    d = build(
        "tower",
        {"base": shapes.box([0, 0, 0], [1, 1, 1]), "top": shapes.box([0.8, 0, 1], [1.8, 1, 1.5])},
    )
    fixed = StaticsModel.build(d)
    free = StaticsModel.build(d, StabilityConfig(fix_supports=False))
    both = frozenset({"base", "top"})
    assert fixed.evaluate(both).failing == ("top",)
    r = free.evaluate(both)
    # The pair's common centre of mass is at x = (0.5·2 + 1.3·1)/3 = 0.77, over the base: the
    # base stands on the ground, the top still overhangs its edge.
    assert r.status == "unstable" and "top" in r.failing
    assert free.evaluate(frozenset({"base"})).stable
    assert any(f.b == "@ground" for f in r.forces)


# -- arches -----------------------------------------------------------------------------------


def test_arch_with_and_without_keystone(build, shapes, solver: str) -> None:
    """A thick semicircular arch of 9 voussoirs stands; without its keystone both halves fall
    inwards, and the least support is a horizontal push outwards on each voussoir beside the gap
    (the keystone's thrust), equal on both sides by symmetry."""
    d = build("arch9", shapes.arch(9, 2.0, 0.25), friction=0.8)
    model = StaticsModel.build(d, StabilityConfig(lp_solver=solver))  # type: ignore[arg-type]
    every = frozenset(e.id for e in d.elements)
    assert set(d.supports) == {"v0", "v8"}
    full = model.evaluate(every)
    assert full.stable and full.psi == pytest.approx(0.0, abs=1e-6)
    assert all(f.normal_force > 0 for f in full.forces)  # a pure compression arch
    gap = every - {"v4"}
    r = model.evaluate(gap)
    assert r.status == "unstable" and set(r.failing) == {"v3", "v5"}
    s = model.needed_support(gap)
    assert set(s.parts) == {"v3", "v5"} and s.minimal
    push = {p: np.sum([q.force for q in s.supports if q.part == p], axis=0) for p in s.parts}
    assert push["v3"][0] < 0 < push["v5"][0]  # outwards, like the missing keystone's thrust
    assert push["v3"][0] == pytest.approx(-push["v5"][0], rel=1e-3)
    assert abs(push["v3"][2]) < 1e-3 * abs(push["v3"][0])
    assert model.evaluate(gap, held=s.parts).stable


@pytest.mark.parametrize(("t_over_r", "stands"), [(0.12, True), (0.06, False)])
def test_arch_minimum_thickness(build, shapes, t_over_r: float, stands: bool) -> None:
    """Heyman's minimum thickness of a semicircular arch is t/R = 0.1075 (continuous arch);
    with hinges only at 32 joints the limit lies just below it: 0.12 stands, 0.06 does not."""
    d = build(f"arch31_{t_over_r}", shapes.arch(31, 2.0, t_over_r), friction=0.8)
    r = StaticsModel.build(d).evaluate(frozenset(e.id for e in d.elements))
    assert r.stable is stands
    if not stands:
        assert r.failing and r.psi > 0


# -- a wall with a course missing -------------------------------------------------------------


def _wall(shapes) -> dict:
    """Three courses of 0.9 × 0.3 × 0.3 m blocks, each course shifted by a third of a block."""
    meshes = {}
    for c in range(3):
        shift = (c % 3) * 0.3
        for k in range(4):
            x0 = k * 0.9 + shift
            meshes[f"c{c}b{k}"] = shapes.box([x0, 0, 0.3 * c], [x0 + 0.9, 0.3, 0.3 * (c + 1)])
    return meshes


def test_wall_with_a_course_missing(build, shapes) -> None:
    """Course by course the wall stands; a block over a missing course touches nothing and is
    rejected before any solver runs; a block whose longer bearing is missing tips over."""
    d = build("wall3", _wall(shapes))
    model = StaticsModel.build(d)
    c0 = frozenset(f"c0b{k}" for k in range(4))
    c1 = frozenset(f"c1b{k}" for k in range(4))
    assert model.evaluate(c0, tuple(sorted(c1))).stable
    assert model.evaluate(c0 | c1, tuple(f"c2b{k}" for k in range(4))).stable
    # Course 1 missing: c2b1 (x 1.5–2.4) has nothing under it.
    r = model.evaluate(c0, ("c2b1",))
    assert r.status == "floating" and r.floating == ("c2b1",) and not r.admissible
    assert r.solver == "none" and r.psi == float("inf")
    # c1b1 (x 1.2–2.1, centre 1.65) bears on c0b1 (x 0.9–1.8) over 0.6 m and on c0b2 over
    # 0.3 m. Without c0b2 its centre lies over the bearing 1.2–1.8: it stands. Without c0b1
    # the bearing is 1.8–2.1 and the centre overhangs it by 0.15 m: it tips.
    assert model.evaluate(c0 - {"c0b2"}, ("c1b1",)).stable
    tipped = model.evaluate(c0 - {"c0b1"}, ("c1b1",))
    assert tipped.status == "unstable" and tipped.failing == ("c1b1",)
    # Tension at the bearing's far edge (lever 0.3) balances the overhang (lever 0.15).
    assert tipped.psi == pytest.approx(0.15 / 0.3, rel=1e-5)


# -- a cantilever of connected segments --------------------------------------------------------


def _cantilever(build, shapes):
    meshes = {"root": shapes.box([-0.5, 0, 0], [0, 0.2, 1.0])}
    for k in range(3):
        meshes[f"s{k}"] = shapes.box([k, 0, 0.8], [k + 1, 0.2, 1.0])
    return build(
        "cantilever", meshes, supports=("root",), joint_model="connected", material="timber"
    )


@pytest.mark.parametrize("capacity_share", [1.1, 0.9])
def test_connected_cantilever(build, shapes, capacity_share: float) -> None:
    """Three 1 m timber segments cantilevered from a fixed root, joined end to end.

    Statically determinate: the joint at x = k carries the moment of the segments beyond it,
    W Σ_{j ≥ k} (j + 0.5 - k), i.e. 4.5 W, 2 W and 0.5 W; ψ_connected is their sum over the four
    parts. Within capacity the state stands; with the root's capacity below 4.5 W it does not.
    """
    d = _cantilever(build, shapes)
    W = d.element("s0").mass * G
    cfg = StabilityConfig(moment_capacity=capacity_share * 4.5 * W)
    model = StaticsModel.build(d, cfg)
    every = frozenset(e.id for e in d.elements)
    r = model.evaluate(every)
    assert r.measure == "torque"
    assert r.psi == pytest.approx((4.5 + 2 + 0.5) * W / 4, rel=1e-6)
    moments = {(f.a, f.b): float(np.linalg.norm(f.moment)) for f in r.forces}
    assert moments[("root", "s0")] == pytest.approx(4.5 * W, rel=1e-6)
    assert moments[("s0", "s1")] == pytest.approx(2.0 * W, rel=1e-6)
    assert moments[("s1", "s2")] == pytest.approx(0.5 * W, rel=1e-6)
    assert r.max_utilisation == pytest.approx(1 / capacity_share, rel=1e-6)
    if capacity_share > 1:
        assert r.stable and r.admissible and r.solver == "kkt"
        return
    assert r.status == "unstable" and r.failing and not r.admissible
    assert r.overloaded == (("root", "s0"),)
    s = model.needed_support(every)
    assert s.needed and s.parts
    assert model.evaluate(every, held=s.parts).stable
    # Shorter cantilevers stand: the root joint then carries 2 W.
    assert model.evaluate(frozenset({"root", "s0", "s1"})).stable


def test_threshold_rejects_a_standing_state(build, shapes) -> None:
    """The bound is a necessary condition: ψ above the threshold rejects a state that stands."""
    d = _cantilever(build, shapes)
    W = d.element("s0").mass * G
    strong = StabilityConfig(moment_capacity=10 * W)
    every = frozenset(e.id for e in d.elements)
    assert StaticsModel.build(d, strong).evaluate(every).admissible
    strict = StabilityConfig(moment_capacity=10 * W, psi_threshold=W)
    r = StaticsModel.build(d, strict).evaluate(every)
    assert r.stable and not r.admissible


def test_connected_beam_redistributes_only_when_ductile(build, shapes) -> None:
    """Six 1 m segments between two fixed ends: the elastic joint moments (equal joint
    compliance: min Σ m²) are the simply supported moments W x (6 - x) / 2 at the joints
    x = 0..6 shifted by minus their mean, 2.5 W, so ends carry 2.5 W·m and midspan 2 W·m;
    the best distribution shifts by 2.25 W instead (2.25 W·m at both ends and midspan).
    A capacity of 2.4 W·m fails elastically and holds with plastic redistribution."""
    meshes = {
        "left": shapes.box([-0.5, 0, 0], [0, 0.2, 1.0]),
        "right": shapes.box([6, 0, 0], [6.5, 0.2, 1.0]),
    }
    for k in range(6):
        meshes[f"s{k}"] = shapes.box([k, 0, 0.8], [k + 1, 0.2, 1.0])
    d = build(
        "beam", meshes, supports=("left", "right"), joint_model="connected", material="timber"
    )
    W = d.element("s0").mass * G
    every = frozenset(e.id for e in d.elements)
    r = StaticsModel.build(d, StabilityConfig(moment_capacity=100 * W)).evaluate(every)
    moments = {(f.a, f.b): float(np.linalg.norm(f.moment)) for f in r.forces}
    assert moments[("left", "s0")] == pytest.approx(2.5 * W, rel=1e-6)
    assert moments[("s2", "s3")] == pytest.approx(2.0 * W, rel=1e-6)
    brittle = StaticsModel.build(d, StabilityConfig(moment_capacity=2.4 * W)).evaluate(every)
    assert brittle.status == "unstable"
    assert set(brittle.overloaded) == {("left", "s0"), ("right", "s5")}
    ductile = StabilityConfig(moment_capacity=2.4 * W, plastic_redistribution=True)
    assert StaticsModel.build(d, ductile).evaluate(every).stable
    too_weak = StabilityConfig(moment_capacity=2.2 * W, plastic_redistribution=True)
    assert not StaticsModel.build(d, too_weak).evaluate(every).stable
