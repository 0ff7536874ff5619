"""The way-in look-ahead: a block in a well has a way in from above until a lid closes it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planner.bounds.wayin import WayIn, shut_in, sphere_directions
from planner.config import SearchConfig, StabConfig, WayInConfig
from planner.deadline import Deadline
from planner.design import Design
from planner.logic import domain_of
from planner.nlp.workspace import Workspace
from planner.robots import load_fleet
from planner.scene import Scene
from planner.search import BoundCall, Candidate, SearchContext, _looking_ahead, candidate_orders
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
    free = way.free("block", WALLS)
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


@pytest.fixture(scope="module")
def channel(tmp_path_factory: pytest.TempPathFactory) -> Design:
    """Two 0.4 m blocks end to end (2 cm apart) in a roofed channel 0.2 m wider and higher
    than they are, its two ends against them: each gets in along the channel, through the
    other's place."""
    from helpers import box

    from tests.planner.bounds.conftest import write_bundle

    meshes = {
        "a": box((0.4, 0.4, 0.4), (0.0, 0.0, 0.2)),
        "b": box((0.4, 0.4, 0.4), (0.42, 0.0, 0.2)),
        "side_n": box((1.02, 0.2, 0.6), (0.11, 0.5, 0.3)),
        "side_s": box((1.02, 0.2, 0.6), (0.11, -0.5, 0.3)),
        "end_w": box((0.2, 0.8, 0.6), (-0.3, 0.0, 0.3)),
        "end_e": box((0.2, 1.2, 0.6), (0.72, 0.0, 0.3)),
        "roof": box((1.02, 1.2, 0.1), (0.11, 0.0, 0.65)),
        "far": box((0.4, 0.4, 0.4), (3.0, 0.0, 0.2)),
    }
    return write_bundle(tmp_path_factory.mktemp("channel"), meshes, set(meshes) - {"roof"})


def test_the_disassembly_sees_two_parts_that_will_shut_each_other_in(channel: Design) -> None:
    fleet = load_fleet(channel)
    ws = Workspace(channel, fleet, Scene(channel, fleet))
    way = WayIn(channel, ws.scene, ws.meshes)
    blocks = frozenset({"a", "b"})
    everything = frozenset(e.id for e in channel.elements)
    # Nothing placed: the whole comes apart (the roof, a wall, the blocks), and in reverse
    # each part has its way in.
    removed, left = way.disassemble(frozenset(), everything)
    assert left == frozenset() and sorted(removed) == sorted(everything)
    build = removed[::-1]
    assert all(way.wide(u, build[:k]) for k, u in enumerate(build))
    assert way.stuck(frozenset(), everything) == frozenset()
    open_end = frozenset({"side_n", "side_s", "end_w", "roof"})
    assert way.stuck(open_end, everything - open_end) == frozenset()  # b, then a, out east
    # The last end leaves each block its way along the channel while the other is absent ...
    closed = open_end | {"end_e"}
    assert way.wide("a", closed) and way.wide("b", closed)
    assert not way.wide("a", closed | {"b"}) and not way.wide("b", closed | {"a"})
    # ... so looking one step ahead sees nothing, the disassembly both: the last placed is
    # shut in, whichever it is.
    one_step = WayIn(channel, ws.scene, ws.meshes, WayInConfig(disassembly=False))
    assert shut_in(one_step, open_end, ("end_e",), blocks | {"far"}) == ()
    assert way.stuck(closed, blocks | {"far"}) == blocks
    assert shut_in(way, open_end, ("end_e",), blocks | {"far"}) == ("b",)  # a is not near it
    # Already stuck before: not the far block's doing.
    assert shut_in(way, closed, ("far",), blocks) == ()
    # Remembered: asked again, no new query; nor for the same parts around each block.
    n = way.queries
    assert way.stuck(closed, blocks | {"far"}) == blocks and way.queries == n
    assert way.stuck(closed, blocks) == blocks and way.queries == n


def _channel_search(
    channel: Design,
) -> tuple[SearchContext, SearchConfig, frozenset[str], dict[str, Candidate]]:
    """The search on the channel with all but its east end and the blocks placed: its
    context, settings, placed set and B' by the part each order places."""
    fleet = load_fleet(channel)
    ws = Workspace(channel, fleet, Scene(channel, fleet))
    ctx = SearchContext(channel, domain_of(channel), ws, None, WayIn(channel, ws.scene, ws.meshes))
    search = SearchConfig(stab=StabConfig(check_statics=False))
    placed = frozenset({"side_n", "side_s", "end_w", "roof", "far"})
    found, _, _ = candidate_orders(ctx, placed, frozenset(), 1, search, Deadline.never())
    return ctx, search, placed, {item[1][0]: item for item in found}


def test_the_search_defers_the_end_that_leaves_the_blocks_stuck(channel: Design) -> None:
    ctx, search, placed, by = _channel_search(channel)
    never = Deadline.never()
    assert {"a", "b", "end_e"} <= set(by)
    ranked = [by["end_e"], by["b"], by["a"]]
    calls: list[BoundCall] = []
    ahead = _looking_ahead(ctx, ranked, placed, frozenset(), 1, search, calls, never)
    tried = [o for _, o, _ in ahead]
    assert tried[0] == ("a",) and set(tried) == {("a",), ("b",), ("end_e",)}
    assert "shuts in b" in calls[0].reason
    # Looking one step ahead only, the end goes first: nothing is shut in at once.
    one = replace(search, way_in=WayInConfig(disassembly=False))
    ctx.way = WayIn(channel, ctx.workspace.scene, ctx.workspace.meshes, one.way_in)
    plain = [o for _, o, _ in _looking_ahead(ctx, ranked, placed, frozenset(), 1, one, [], never)]
    assert plain[0] == ("end_e",)


def test_when_each_order_is_deferred_the_whole_b_prime_is_looked_at(channel: Design) -> None:
    ctx, search, placed, by = _channel_search(channel)
    never = Deadline.never()
    cut = [by["end_e"]]  # what the ε rule let through: it shuts b in
    asked: list[int] = []

    def more() -> list[Candidate]:
        asked.append(1)
        return [by["end_e"], by["b"], by["a"]]

    ahead = _looking_ahead(ctx, cut, placed, frozenset(), 1, search, [], never, more)
    assert next(ahead)[1] == ("a",) and asked == [1]
    # Without it, a deferred order goes all the same (the end, or b which shuts a in).
    alone = _looking_ahead(ctx, cut, placed, frozenset(), 1, search, [], never)
    assert [o for _, o, _ in alone] in ([("b",), ("end_e",)], [("end_e",), ("b",)])


def test_out_of_its_budget_the_disassembly_leaves_the_order_to_the_one_step_look(
    channel: Design,
) -> None:
    fleet = load_fleet(channel)
    ws = Workspace(channel, fleet, Scene(channel, fleet))
    open_end = frozenset({"side_n", "side_s", "end_w", "roof"})
    blocks = frozenset({"a", "b", "far"})
    hurried = WayIn(channel, ws.scene, ws.meshes, WayInConfig(seconds=0.0))
    assert shut_in(hurried, open_end, ("end_e",), blocks) == ()  # no time: nothing seen
    assert hurried.stuck(open_end | {"end_e"}, blocks, Deadline.after(0.0)) is None
    # What it found is kept: given the time once, it answers within none after.
    assert hurried.stuck(open_end | {"end_e"}, blocks) == {"a", "b"}
    assert hurried.stuck(open_end, blocks | {"end_e"}) == frozenset()
    assert shut_in(hurried, open_end, ("end_e",), blocks) == ("b",)
