"""The symbolic domain: applicable actions, successors, placeability and the subgoal expansion."""

from __future__ import annotations

import itertools

import pytest
from helpers import SHARED_DESIGNS

from planner import load_design
from planner.logic import Action, Domain, SymbolicState, domain_of, expand, subgoal_reached

# a is on the ground; b rests on a; c rests on b; d is on the ground beside a.
CHAIN = Domain(
    elements=("a", "b", "c", "d"),
    neighbors={"a": ("b",), "b": ("a", "c"), "c": ("b",), "d": ()},
    grounded=frozenset({"a", "d"}),
)


def test_only_grounded_or_supported_elements_can_be_picked() -> None:
    picks = [x.element for x in CHAIN.applicable(SymbolicState())]
    assert picks == ["a", "d"]
    placed = SymbolicState(placed=frozenset({"a"}))
    assert [x.element for x in CHAIN.applicable(placed)] == ["b", "d"]


def test_one_element_goes_through_the_four_actions() -> None:
    s = SymbolicState()
    for name, agent in [
        ("pick", "crane"),
        ("liftUp", "crane"),
        ("handover", "mobile"),
        ("place", "mobile"),
    ]:
        action = Action(name, agent, "a")  # type: ignore[arg-type]
        assert action in CHAIN.applicable(s)
        s = CHAIN.succ(s, action)
    assert s.placed == {"a"} and not s.in_hand


def test_inapplicable_actions_are_refused() -> None:
    with pytest.raises(ValueError, match="not applicable"):
        CHAIN.succ(SymbolicState(), Action("place", "mobile", "a"))
    with pytest.raises(ValueError, match="not applicable"):
        CHAIN.succ(SymbolicState(), Action("pick", "crane", "c"))  # floats


def test_crane_fetches_the_next_while_the_mobile_robot_places() -> None:
    s = SymbolicState()
    for action in [
        Action("pick", "crane", "a"),
        Action("liftUp", "crane", "a"),
        Action("handover", "mobile", "a"),
    ]:
        s = CHAIN.succ(s, action)
    names = {(x.name, x.element) for x in CHAIN.applicable(s)}
    # b may be picked: it rests on a, which the mobile robot is about to place.
    assert names == {("place", "a"), ("pick", "b"), ("pick", "d")}
    s = CHAIN.succ(s, Action("pick", "crane", "b"))
    s = CHAIN.succ(s, Action("liftUp", "crane", "b"))
    # no handover while the mobile robot still holds a
    assert [x.name for x in CHAIN.applicable(s)] == ["place"]


def test_expansion_yields_one_skeleton_per_order() -> None:
    skeletons = list(expand(CHAIN, SymbolicState(), 2, max_skeletons=50))
    orders = [sk.elements for sk in skeletons]
    assert len(orders) == len(set(orders))
    assert set(orders) == {("a", "b"), ("a", "d"), ("d", "a")}
    for sk in skeletons:
        assert len(sk.actions) == 8 and subgoal_reached(
            SymbolicState(), CHAIN.after(SymbolicState(), sk), 2
        )


def test_expansion_respects_its_budget_and_the_end_of_the_design() -> None:
    assert len(list(expand(CHAIN, SymbolicState(), 1, max_skeletons=1))) == 1
    almost = SymbolicState(placed=frozenset({"a", "b", "d"}))
    (only,) = expand(CHAIN, almost, 3)  # n_h shrinks to what is left
    assert only.elements == ("c",)


def test_priority_orders_the_candidates() -> None:
    domain = Domain(CHAIN.elements, CHAIN.neighbors, CHAIN.grounded, priority=lambda e, _: -ord(e))
    first = next(expand(domain, SymbolicState(), 1))
    assert first.elements == ("d",)


def test_domain_of_the_wall() -> None:
    design = load_design(SHARED_DESIGNS / "wall_52")
    domain = domain_of(design)
    first = domain.placeable_set(frozenset())
    assert set(first) == set(design.supports) and len(first) == 10


def _lexicographic_orders(domain: Domain, placed: frozenset[str], n: int):  # type: ignore[no-untyped-def]
    """Every placement order of n parts, each placeable after the ones before it, the picks
    at each step in ``applicable``'s order: the orders of the breadth-first expansion's
    skeletons, in its sequence (all skeletons are equally long; the sequential interleaving
    of an order is its first)."""
    if n == 0:
        yield ()
        return
    for a in domain.applicable(SymbolicState(placed=placed)):
        for rest in _lexicographic_orders(domain, placed | {a.element}, n - 1):
            yield (a.element, *rest)


def test_three_part_skeletons_are_found_on_a_wide_front() -> None:
    """40 parts on the ground, each with one on top: breadth first, the 20 000-node budget went
    to the partial sequences of the first two placements and no skeleton of three was found."""
    ground = [f"g{i:02d}" for i in range(40)]
    top = [f"t{i:02d}" for i in range(40)]
    neighbors = {g: (t,) for g, t in zip(ground, top, strict=True)}
    neighbors |= {t: (g,) for g, t in zip(ground, top, strict=True)}
    domain = Domain(tuple(ground + top), neighbors, frozenset(ground))
    for n_h in (2, 3):
        found = [sk.elements for sk in expand(domain, SymbolicState(), n_h, max_nodes=20_000)]
        want = list(itertools.islice(_lexicographic_orders(domain, frozenset(), n_h), 20))
        assert found == want
    assert found[0] == ("g00", "g01", "g02") and found[1] == ("g00", "g01", "g03")


def test_demoted_parts_are_picked_after_all_others() -> None:
    """With the priority alone, the part it ranks first is in every one of the 20 orders of
    n_h = 2; demoted, it is in none of them while others can go, and still found where it is
    the only part left to place."""
    ground = [f"g{i:02d}" for i in range(40)]
    domain = Domain(
        tuple(ground),
        {g: () for g in ground},
        frozenset(ground),
        priority=lambda e, _soon: 0.0 if e == "g07" else 1.0,
    )
    plain = [sk.elements for sk in expand(domain, SymbolicState(), 2)]
    assert len(plain) == 20 and all("g07" in order for order in plain)
    assert plain[0] == ("g07", "g00")
    demoted = [sk.elements for sk in expand(domain.demoting({"g07"}), SymbolicState(), 2)]
    assert len(demoted) == 20 and not any("g07" in order for order in demoted)
    assert demoted[0] == ("g00", "g01")  # the others in the priority's (here the design's) order
    alone = SymbolicState(placed=frozenset(ground) - {"g07"})
    assert [sk.elements for sk in expand(domain.demoting({"g07"}), alone, 1)] == [("g07",)]
