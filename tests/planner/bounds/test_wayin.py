"""The way-in look-ahead: a block in a well has a way in from above until a lid closes it."""

from __future__ import annotations

import numpy as np
import pytest

from planner.bounds.base import Deadline
from planner.bounds.stab import StabConfig
from planner.bounds.wayin import WayIn, WayInConfig, shut_in, sphere_directions
from planner.design import Design
from planner.logic import domain_of
from planner.nlp.workspace import Workspace
from planner.robots import load_fleet
from planner.scene import Scene
from planner.search import BoundCall, SearchConfig, SearchContext, _looking_ahead, candidate_orders
from tests.planner.conftest import WALLS


@pytest.fixture(scope="module")
def way(well: Design) -> WayIn:
    fleet = load_fleet(well)
    ws = Workspace(well, fleet, Scene(well, fleet))
    return WayIn(well, ws.scene, ws.meshes)


def test_directions_cover_the_sphere_evenly() -> None:
    D = sphere_directions(400)
    assert np.allclose(np.linalg.norm(D, axis=1), 1.0)
    assert np.abs(D.mean(axis=0)).max() < 0.01  # no side favoured
    # Every direction of a finer lattice has one of these within 12°.
    fine = sphere_directions(4000)
    assert np.degrees(np.arccos(np.clip((fine @ D.T).max(axis=1), -1, 1))).max() < 12.0


def test_a_block_in_a_well_gets_in_from_above_only(way: WayIn) -> None:
    assert way.free_directions("block", ()) > 0
    n_open = way.free_directions("block", (), limit=None)
    n_well = way.free_directions("block", WALLS, limit=None)
    assert 0 < n_well < n_open / 10  # a narrow cone round the vertical
    D = sphere_directions(way.config.directions)
    free = [v for v in D if way._clear("block", way.design.element("block").T_world_element, v)]
    assert len(free) == n_well and all(v[2] > 0.9 for v in free)


def test_the_lid_shuts_it_in(way: WayIn) -> None:
    assert way.free_directions("block", WALLS | {"lid"}) == 0
    assert shut_in(way, WALLS, ("lid",), {"block", "far"}) == ("block",)
    # With one wall missing the block gets in from the side under the lid.
    three = WALLS - {"wall_e"}
    assert way.free_directions("block", three | {"lid"}) > 0
    assert shut_in(way, three, ("lid",), {"block", "far"}) == ()
    # Already shut in before: not the lid's doing.
    assert shut_in(way, WALLS | {"lid"}, ("far",), {"block"}) == ()
    # The fourth wall leaves it the few directions round the vertical, fewer than `narrow`:
    # as good as shut in (its motion fails); with `narrow` = 1 only none would count.
    n_well = way.free_directions("block", WALLS, limit=None)
    assert 0 < n_well < way.config.narrow
    assert shut_in(way, three, ("wall_e",), {"block"}) == ("block",)
    lax = WayIn(way.design, way.scene, way.meshes, WayInConfig(narrow=1))
    assert shut_in(lax, three, ("wall_e",), {"block"}) == ()


def test_far_parts_are_not_looked_at(way: WayIn) -> None:
    assert way.near(("lid",), ["block", "far", "lid"]) == ["block"]


def test_the_search_tries_the_part_before_the_order_that_shuts_it_in(
    well: Design, way: WayIn
) -> None:
    fleet = load_fleet(well)
    ws = Workspace(well, fleet, way.scene)
    ctx = SearchContext(well, domain_of(well), ws, None, way)
    search = SearchConfig(stab=StabConfig(check_statics=False))
    placed = WALLS | {"far"}
    found, _, _ = candidate_orders(ctx, placed, frozenset(), 1, search, Deadline.never())
    lid_only = [item for item in found if item[1] == ("lid",)]
    assert lid_only, found
    calls: list[BoundCall] = []
    never = Deadline.never()
    ahead = _looking_ahead(ctx, lid_only, placed, frozenset(), 1, search, calls, never)
    tried = [o for _, o, _ in ahead]
    assert tried == [("block",), ("lid",)]
    assert [c.bound for c in calls] == ["wayin", "wayin"]
    assert "shuts in block" in calls[0].reason
    # Switched off: the order as P_stab ranked it.
    off = SearchConfig(stab=search.stab, way_in=WayInConfig(enabled=False))
    plain = [o for _, o, _ in _looking_ahead(ctx, lid_only, placed, frozenset(), 1, off, [], never)]
    assert plain == [("lid",)]


def test_two_parts_that_shut_each_other_in_are_tried_at_once(tube: Design) -> None:
    fleet = load_fleet(tube)
    ws = Workspace(tube, fleet, Scene(tube, fleet))
    way = WayIn(tube, ws.scene, ws.meshes)
    walls = frozenset({"side_n", "side_s", "end_w", "end_e", "roof"})
    assert way.free_directions("a", walls) > 0 and way.free_directions("b", walls) > 0
    assert shut_in(way, walls, ("b",), {"a"}) == ("a",)
    assert shut_in(way, walls, ("a",), {"b"}) == ("b",)
    ctx = SearchContext(tube, domain_of(tube), ws, None, way)
    search = SearchConfig(stab=StabConfig(check_statics=False))
    found, _, _ = candidate_orders(ctx, walls, frozenset(), 1, search, Deadline.never())
    by = {o[0]: item for item in found for o in [item[1]]}
    assert set(by) == {"a", "b", "far"}
    calls: list[BoundCall] = []
    never = Deadline.never()
    ranked = [by["a"], by["far"], by["b"]]
    ahead = _looking_ahead(ctx, ranked, walls, frozenset(), 1, search, calls, never)
    # Not held back behind "far" (waiting would help neither); equally narrow, so a first.
    assert [o for _, o, _ in ahead] == [("a",), ("b",), ("far",)]
    assert sum("directions free" in c.reason for c in calls) == 2
