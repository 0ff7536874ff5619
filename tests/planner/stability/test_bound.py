"""The bound around ψ (§V-D.3): ψ_neighbors, the no-contact test, inputs, deadlines, order."""

from __future__ import annotations

import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.config import StabilityConfig
from planner.deadline import Deadline
from planner.stability import StaticsModel, UnknownElementError, floating_candidates, psi_neighbors


@pytest.fixture(scope="module")
def wall(build, shapes):
    """Three courses of four blocks, each course shifted by a third of a block."""
    meshes = {}
    for c in range(3):
        for k in range(4):
            x0 = k * 0.9 + 0.3 * c
            meshes[f"c{c}b{k}"] = shapes.box([x0, 0, 0.3 * c], [x0 + 0.9, 0.3, 0.3 * (c + 1)])
    return build("wall_bound", meshes)


C0 = frozenset(f"c0b{k}" for k in range(4))


def test_psi_neighbors_counts_placed_neighbours_only(wall) -> None:
    """-1/|W| Σ |N(w) ∩ U|: c1b0 and c1b1 each bear on two blocks of course 0; c1b1 also
    touches c1b0 sideways, which counts only once c1b0 is placed."""
    assert psi_neighbors(wall, C0, ()) == 0.0
    assert psi_neighbors(wall, frozenset(), ("c0b0",)) == 0.0
    assert psi_neighbors(wall, C0, ("c1b0",)) == -2.0
    assert psi_neighbors(wall, C0, ("c1b0", "c1b1")) == -2.0
    assert psi_neighbors(wall, C0 | {"c1b0"}, ("c1b1",)) == -3.0
    # c2b0 (x 0.6–1.5) lies on c1b0 and c1b1; only c1b0 is placed.
    assert psi_neighbors(wall, C0 | {"c1b0"}, ("c1b1", "c2b0")) == pytest.approx(-(3 + 1) / 2)


def test_no_contact_is_rejected_before_any_solver(wall) -> None:
    """A candidate touching nothing placed before it floats; order within W matters."""
    model = StaticsModel.build(wall)
    assert floating_candidates(wall, C0, ("c1b0", "c2b0")) == ()
    assert floating_candidates(wall, C0, ("c2b0", "c1b0")) == ("c2b0",)
    r = model.evaluate(C0, ("c2b0", "c1b0"))
    assert r.status == "floating" and r.floating == ("c2b0",) and r.solver == "none"
    assert not r.admissible and r.forces == ()
    assert model.evaluate(C0, ("c1b0", "c2b0")).admissible
    # A held part never floats: a robot carries it.
    assert model.evaluate(C0, ("c2b0",), held=("c2b0",)).status != "floating"


def test_group_without_support_floats(wall) -> None:
    """Placed parts that touch each other but nothing anchored are a floating group."""
    model = StaticsModel.build(wall)
    r = model.evaluate(frozenset({"c1b1", "c2b1"}))
    assert r.status == "floating" and set(r.floating) == {"c1b1", "c2b1"}
    s = model.needed_support(frozenset({"c1b1", "c2b1"}))
    assert s.status == "floating" and set(s.parts) == {"c1b1", "c2b1"}
    assert all(p.kind == "hold" and p.force[2] > 0 for p in s.supports)


def test_bad_input_names_the_elements(wall) -> None:
    """Unknown ids raise a KeyError subclass naming them; bad configs raise ValueError."""
    model = StaticsModel.build(wall)
    with pytest.raises(UnknownElementError) as err:
        model.evaluate(C0, ("nope", "c1b0"), held=("also-nope",))
    assert err.value.elements == ("also-nope", "nope")
    with pytest.raises(ValueError, match="friction_facets"):
        StabilityConfig(friction_facets=2)
    with pytest.raises(ValueError, match="moment_capacity"):
        StabilityConfig(moment_capacity=0.0)


def test_deadline_in_the_past_times_out(wall) -> None:
    """Every solve takes a deadline; one already passed gives a status, not an exception."""
    model = StaticsModel.build(wall)
    r = model.evaluate(C0, ("c1b0",), deadline=Deadline(time.monotonic() - 1.0))
    assert r.status == "timeout" and not r.admissible


def test_fixed_parts_only_stand(wall) -> None:
    """A state of supports alone needs no solver."""
    r = StaticsModel.build(wall).evaluate(C0)
    assert r.stable and r.psi == 0.0 and r.solver == "none"


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(order=st.permutations(list(range(8))))
def test_warm_start_does_not_change_results(wall, order: list[int]) -> None:
    """HiGHS hot-starts from the previous state's basis: ψ must not depend on call order."""
    states = [
        (C0, ("c1b0",)), (C0, ("c1b1", "c1b2")), (C0 - {"c0b1"}, ("c1b1",)),
        (C0 - {"c0b2"}, ("c1b1",)), (C0, ("c1b0", "c1b1", "c1b2", "c1b3")),
        (C0 | {f"c1b{k}" for k in range(4)}, ("c2b0",)), (C0 - {"c0b0"}, ("c1b0",)),
        (C0 - {"c0b3"}, ("c1b2", "c1b3")),
    ]  # fmt: skip
    model = StaticsModel.build(wall, StabilityConfig(lp_solver="highs"))
    fresh = {k: StaticsModel.build(wall).evaluate(*states[k]).psi for k in range(len(states))}
    for k in order:
        assert model.evaluate(*states[k]).psi == pytest.approx(fresh[k], rel=1e-6, abs=1e-7)


@settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    dx=st.floats(-0.9, 0.9),
    dy=st.floats(-0.9, 0.9),
    length=st.floats(0.5, 2.0),
    height=st.floats(0.1, 1.0),
)
def test_block_stands_iff_its_centre_is_over_the_bearing(
    build, shapes, dx: float, dy: float, length: float, height: float
) -> None:
    """A box of length × 1 × height on a fixed unit cube, shifted by (dx, dy): it stands iff
    its centre of mass lies over the contact rectangle (μ large, so it cannot slide)."""
    cx, cy = 0.5 + dx, 0.5 + dy  # the top box's centre
    lo = (cx - length / 2, cy - 0.5, 1.0)
    hi = (cx + length / 2, cy + 0.5, 1.0 + height)
    inside = 0.0 <= cx <= 1.0 and 0.0 <= cy <= 1.0
    margin = min(abs(cx), abs(cx - 1), abs(cy), abs(cy - 1))
    overlap_x = min(hi[0], 1.0) - max(lo[0], 0.0)
    overlap_y = min(hi[1], 1.0) - max(lo[1], 0.0)
    if margin < 0.02 or overlap_x < 0.05 or overlap_y < 0.05:
        return  # too close to the edge to call, or too small a contact to be one
    d = build("hyp", {"base": shapes.box((0, 0, 0), (1, 1, 1)), "top": shapes.box(lo, hi)},
              supports=("base",), friction=1.0)  # fmt: skip
    r = StaticsModel.build(d).evaluate(frozenset({"base"}), ("top",))
    assert r.stable is inside, (cx, cy, r.psi)
