"""The real designs of shared/designs: a wall that stands course by course, a vault that needs
falsework (README of shared/designs; paper §IV-C, §V-D.3)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from helpers import SHARED_DESIGNS

import planner
from planner.config import StabilityConfig
from planner.stability import StaticsModel

SHARED = SHARED_DESIGNS


def load_into_supports(design, result) -> np.ndarray:
    """(3,) total force the free parts put on the fixed ones (and the ground), N."""
    fixed = set(design.supports) | {"@ground"}
    total = np.zeros(3)
    for f in result.forces:
        if f.b in fixed and f.a not in fixed:
            total += f.force  # forces act on b
        elif f.a in fixed and f.b not in fixed:
            total -= f.force
    return total


def free_weight(design, parts) -> float:
    """Weight of the parts that are not supports, N."""
    return sum(design.element(p).mass * 9.81 for p in parts if p not in design.supports)


def test_wall_52_every_course_stands(wall_52, shapes) -> None:
    """Courses by height of the centre of mass; each course placed on the ones below stands,
    as candidates W on U and as the new placed set."""
    model = StaticsModel.build(wall_52)
    levels = shapes.courses(wall_52)
    assert len(levels) == 5 and len(levels[0]) == 10
    placed: frozenset[str] = frozenset()
    for course in levels:
        r = model.evaluate(placed, tuple(course))
        assert r.stable and r.admissible, (course, r.reason)
        assert r.psi == pytest.approx(0.0, abs=1e-6)
        placed |= set(course)
        assert model.evaluate(placed).stable
    assert placed == {e.id for e in wall_52.elements}
    # Global equilibrium: the courses above weigh on the bottom course, nothing else.
    load = load_into_supports(wall_52, model.evaluate(placed))
    assert load == pytest.approx([0, 0, -free_weight(wall_52, placed)], abs=1e-3 * abs(load[2]))


def test_wall_52_block_by_block_in_height_order_stands(wall_52) -> None:
    """Finer than courses: one block at a time, lowest centre of mass first."""
    model = StaticsModel.build(wall_52)
    order = sorted(wall_52.elements, key=lambda e: (round(float(e.com_world[2]), 3), e.id))
    placed: frozenset[str] = frozenset()
    for e in order:
        r = model.evaluate(placed, (e.id,))
        assert r.stable, (e.id, r.reason)
        placed |= {e.id}


def test_crossvault_lower_states_need_support(crossvault_184, shapes) -> None:
    """The dry cross vault stands when complete; its lower partial states do not, and the
    support analysis names the parts to shore, after which the state stands."""
    model = StaticsModel.build(crossvault_184)
    levels = shapes.courses(crossvault_184)
    every = frozenset(e.id for e in crossvault_184.elements)
    assert model.evaluate(every).stable
    placed: frozenset[str] = frozenset()
    verdicts = []
    for course in levels:
        placed |= set(course)
        verdicts.append(model.evaluate(placed))
    assert verdicts[-1].stable
    unstable = [k for k, v in enumerate(verdicts) if not v.stable]
    # The springer stacks stand alone; from the first course that leans over the void to the
    # last one before the crown closes, every state needs falsework.
    assert unstable, "some partial state of a dry vault must need falsework"
    assert min(unstable) < len(levels) // 2, "the lower half already needs support"
    assert unstable == list(range(min(unstable), len(levels) - 1))
    # The lowest unstable state: which parts, where, and does shoring them make it stand?
    k = min(unstable)
    state = frozenset().union(*levels[: k + 1])
    r = verdicts[k]
    assert r.failing and set(r.failing) <= state
    s = model.needed_support(state)
    assert s.needed and s.status == "supported" and s.parts
    assert set(s.parts) <= state - set(crossvault_184.supports)
    assert all(p.part in s.parts for p in s.supports)
    assert model.evaluate(state, held=s.parts).stable
    # One part already shored stays in the structure, fixed: the rest is found around it.
    first, *_ = s.parts
    around = model.needed_support(state, held=(first,))
    assert around.status in ("supported", "stable") and first not in around.parts
    assert model.evaluate(state, held=(first, *around.parts)).stable


def test_crossvault_backends_agree(crossvault_184, shapes) -> None:
    """PIQP (interior point) and HiGHS (warm-started simplex) give the same ψ on the lower
    courses (HiGHS needs seconds per state beyond them)."""
    piqp = StaticsModel.build(crossvault_184, StabilityConfig(lp_solver="piqp"))
    highs = StaticsModel.build(crossvault_184, StabilityConfig(lp_solver="highs", time_limit=60))
    placed: frozenset[str] = frozenset()
    for course in shapes.courses(crossvault_184)[:7]:
        placed |= set(course)
        a, b = piqp.evaluate(placed), highs.evaluate(placed)
        assert a.status == b.status
        assert a.psi == pytest.approx(b.psi, rel=1e-4, abs=1e-6)


def test_timber_frame_joints_are_connected() -> None:
    """The reciprocal frame's contacts are overlap joints (joinery not modelled): with
    ``joints_as_connected`` they carry wrenches, and the whole frame hangs on its two supports."""
    d = planner.load_design(
        f"{SHARED}/timber_reciprocal_144", supports=("b068", "b082"), overlaps="joints"
    )
    model = StaticsModel.build(d)
    every = frozenset(e.id for e in d.elements)
    r = model.evaluate(every)
    assert r.measure == "torque" and r.solver == "kkt"
    assert r.stable and 0 < r.max_utilisation < 1 and r.psi > 0
    # The two supports carry the whole frame: joint forces into them sum to its weight.
    load = load_into_supports(d, r)
    assert load == pytest.approx([0, 0, -free_weight(d, every)], abs=1e-6 * abs(load[2]))
    # As dry point contacts the same frame cannot stand: a point carries no moment.
    as_dry = replace(d, contacts=tuple(replace(c, model="dry") for c in d.contacts))
    dry = StaticsModel.build(as_dry, StabilityConfig(joints_as_connected=False))
    r = dry.evaluate(every)
    assert r.measure == "tension" and not r.stable and r.failing


@pytest.fixture(scope="module")
def pavilion(tmp_path_factory: pytest.TempPathFactory):
    """The 376-cassette pavilion: the committed sample, else generated by planner.samples."""
    committed = Path(__file__).resolve().parents[3] / "samples" / "pavilion-376.zip"
    if committed.exists():
        return planner.load_design(committed)
    samples = pytest.importorskip("planner.samples")
    path = tmp_path_factory.mktemp("pavilion") / "pavilion-376.zip"
    samples.generate_bundle("pavilion", path)
    return planner.load_design(path)


@pytest.mark.slow
def test_pavilion_connected_states(pavilion) -> None:
    """The connected pavilion: complete, it stands on its feet with the default capacities;
    half built, cantilevered cassettes overload joints, and holding the parts support names
    makes the elastic check pass. Every evaluation is one factorisation, well under 50 ms."""
    model = StaticsModel.build(pavilion)
    every = frozenset(e.id for e in pavilion.elements)
    full = model.evaluate(every)
    assert full.measure == "torque" and full.solver == "kkt" and full.stable
    assert full.seconds < 0.05
    nb = pavilion.neighbors
    order, seen = list(pavilion.supports), set(pavilion.supports)
    for part in order:  # breadth first from the feet: every prefix touches what came before
        for n in nb[part]:
            if n not in seen:
                seen.add(n)
                order.append(n)
    half = frozenset(order[: len(order) // 2])
    r = model.evaluate(half)
    assert r.status == "unstable" and r.overloaded and r.failing
    s = model.needed_support(half)
    assert s.status == "supported" and s.parts and s.minimal
    assert model.evaluate(half, held=s.parts).stable
    assert all(np.linalg.norm(p.force) > 0 for p in s.supports)
    # Building on with those parts still shored: the new supports are found with them in the
    # structure, fixed (as the planner keeps them), and together they hold the larger state.
    more = frozenset(order[: len(order) * 3 // 5])
    grown = model.needed_support(more, held=s.parts)
    assert grown.status in ("supported", "stable")
    assert not set(grown.parts) & set(s.parts)
    assert model.evaluate(more, held=(*s.parts, *grown.parts)).stable
