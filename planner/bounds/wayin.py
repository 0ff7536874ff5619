"""The way in: can a part still be moved straight into its target past the placed ones?

A look-ahead of the search (:mod:`planner.search`), not one of the paper's bounds. A part whose
neighbours all stand before it must be set down into the gap they leave; once that gap has
closed around it, no motion of the robots reaches it, and the bounds can only say so after
their restarts have run out: such a part is placeable (P_pose and P_seq feasible) until a
neighbour's placement shuts it in, and no pose is found afterwards.

The test here is the classic one of assembly planning (a part is removable when some
translation frees it, the local and global blocking of Wilson and Latombe's non-directional
blocking graph, read straight): a part has a *way in* when, for one of ``directions`` unit
vectors spread evenly over the sphere, its mesh moved from the target along that vector by
every ``step`` up to ``distance`` stays clear of the placed parts' meshes (within the element
tolerance of :mod:`planner.scene`), of the keep-outs and of the ground. Translations only: a
part may need a turn on its way in, so having no way in is not a proof that it cannot be placed
(parts that were placed can have none of 100 directions free at 0.3 m) — the search therefore
only *defers* an order that takes a nearby part's last ways in (leaves it fewer than ``narrow``,
:func:`shut_in`), it never rejects one.

The directions are a lattice, about 20° apart at 100: a way in narrower than that — a part
slid exactly along faces it touches, or straight down a well with a few millimetres to spare —
is not seen, so such a part counts as shut in already and no order is deferred on its account.

Each query of a part that has a way in usually stops at its first direction: the last free
direction found for each part is tried first.

Looking one step ahead misses the tangles: a placement that leaves two or three parts each a
way in with the others absent, but none once the others stand — whichever is placed last is
shut in, and going back must undo and redo each part for the other. :meth:`WayIn.stuck` looks
all the way ahead, by
disassembly (the other classic of assembly planning): from the complete structure, remove one by
one any part that has a wide way *out* with the rest standing; reversed, that is an order placing
each part with a wide way in. Removing a part never takes another's way out, so the greedy
removal finds such an order whenever one exists (by this test), and what it cannot remove is
the same whichever it removes first: the *stuck* parts, of which the last one placed, in any
order, is shut in. The whole pavilion comes apart so (no part stuck with nothing placed), and
the search defers an order that makes a nearby part stuck (:func:`shut_in`).

A part's ways in depend only on the placed parts near it (within ``distance`` of its box):
the counts are remembered by that set, so the disassembly after each candidate order queries
only the parts whose surroundings it changed.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Collection, Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planner.config import WayInConfig
from planner.deadline import Deadline
from planner.design import Design
from planner.meshes import ElementMeshes
from planner.scene import Scene

Array = NDArray[np.float64]


def sphere_directions(n: int) -> Array:
    """(n, 3) unit vectors spread evenly over the sphere (Fibonacci lattice), from nearly
    straight up to nearly straight down."""
    i = np.arange(n) + 0.5
    polar = np.arccos(1.0 - 2.0 * i / n)
    azimuth = np.pi * (1.0 + 5.0**0.5) * i
    return np.stack(
        [np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)], axis=1
    )


def _meet(a: Array, b: Array, grow: float = 0.0) -> bool:
    """Whether two (2, 3) boxes meet, ``a`` grown by ``grow`` on every side."""
    return bool(np.all(a[0] - grow <= b[1]) and np.all(a[1] + grow >= b[0]))


@dataclass(eq=False)
class WayIn:
    """Way-in queries of one design's parts (not thread-safe).

    A direction is a way in for a part when its sweep is clear of the site (ground, keep-outs)
    and of each placed part around it: each of these verdicts — one part, one direction, one
    other part — is found once, when a query first needs it, and kept; a query is then mostly
    a look-up. The scene's placed set is not used.
    """

    design: Design
    scene: Scene
    meshes: ElementMeshes
    config: WayInConfig = field(default_factory=WayInConfig)
    seconds: float = 0.0
    """Wall time spent in queries so far."""
    queries: int = 0
    """Way-in queries run so far (the remembered ones not counted)."""
    _dirs: Array = field(init=False)
    _last: dict[str, int] = field(default_factory=dict)
    _around: dict[str, tuple[str, ...]] = field(default_factory=dict)
    _around_set: dict[str, frozenset[str]] = field(default_factory=dict)
    _index: dict[str, dict[str, int]] = field(default_factory=dict)
    _boxes: dict[str, list[Array]] = field(default_factory=dict)
    _site: dict[str, NDArray[np.int16]] = field(default_factory=dict)
    _pairs: dict[str, NDArray[np.int16]] = field(default_factory=dict)
    _ways: dict[tuple[str, frozenset[str]], int] = field(default_factory=dict)
    _stuck: OrderedDict[tuple[frozenset[str], frozenset[str]], frozenset[str]] = field(
        default_factory=OrderedDict
    )

    def __post_init__(self) -> None:
        self._dirs = sphere_directions(self.config.directions)

    def _poses(self, eid: str, j: int) -> Iterator[Array]:
        """The tested poses of ``eid`` moved out of its target along direction ``j``."""
        T0 = self.design.element(eid).T_world_element
        n = round(self.config.distance / self.config.step)
        for s in self.config.step * np.arange(1, n + 1):
            T = T0.copy()
            T[:3, 3] += s * self._dirs[j]
            yield T

    def _direction_clear(self, eid: str, j: int, standing: NDArray[np.int64]) -> bool:
        """Direction ``j`` of ``eid`` is clear of the site and of the ``standing`` parts
        around it (indices into :meth:`around`).

        Each (direction, part around) pair keeps how many of the tested poses are known clear
        of that part (-1: one is not). The poses not known yet are tested pose after pose,
        each against every standing part that needs it, so that a part in the way near the
        start ends the test before the sweeps of the others. The site (ground, keep-outs)
        counts as one more part, always standing."""
        n = round(self.config.distance / self.config.step)
        site = self._site.setdefault(eid, np.zeros(len(self._dirs), dtype=np.int16))
        done = self._pairs[eid][j]
        known = done[standing]
        if site[j] < 0 or np.any(known < 0):
            return False  # the ground, a keep-out or a standing part is known to be in the way
        todo = standing[known < n]
        if not len(todo) and site[j] == n:
            return True
        others = self._around[eid]
        boxes = self._boxes[eid]
        box = self.scene.element_box(eid)
        tol = self.scene.config.element_tolerance
        for i, T in enumerate(self._poses(eid, j)):
            if site[j] == i:
                if not self.scene.element_site_check(eid, T).valid:
                    site[j] = -1
                    return False
                site[j] = i + 1
            shift = (i + 1) * self.config.step * self._dirs[j]
            now = [k for k in todo if done[k] == i]  # the others are known clear further
            meet = [k for k in now if _meet(box + shift, boxes[k])]
            hit = set(self.scene.hull_hits(eid, T, [others[k] for k in meet]))
            for k in now:
                other = others[k]
                # The hulls overlap where the parts are not convex: the meshes decide.
                if other in hit:
                    T_o = self.design.element(other).T_world_element
                    if self.meshes.element_pair(eid, T, other, T_o, tol, precise=False) is not None:
                        done[k] = -1
                        return False
                done[k] = i + 1
        return True

    def free_directions(self, eid: str, placed: Iterable[str], *, limit: int | None = 1) -> int:
        """How many of the directions are a way in for ``eid`` with ``placed`` standing,
        counted up to ``limit`` (the default: 1 as soon as one is, 0 when none; None: all)."""
        t0 = time.perf_counter()
        standing = self._standing(eid, placed)
        start = self._last.get(eid, 0)
        count = 0
        for j in np.roll(np.arange(len(self._dirs)), -start):
            if self._direction_clear(eid, int(j), standing):
                self._last[eid] = int(j)
                count += 1
                if limit is not None and count >= limit:
                    break
        self.seconds += time.perf_counter() - t0
        self.queries += 1
        return count

    def free(self, eid: str, placed: Iterable[str]) -> Array:
        """(m, 3) the directions that are a way in for ``eid`` with ``placed`` standing."""
        standing = self._standing(eid, placed)
        ok = [j for j in range(len(self._dirs)) if self._direction_clear(eid, j, standing)]
        return self._dirs[ok]

    def around(self, eid: str) -> frozenset[str]:
        """The parts that can take a way in of ``eid``: their boxes within ``distance`` (and a
        step) of its box."""
        if eid not in self._around:
            b = self.scene.element_box(eid)
            d = self.config.distance + self.config.step
            self._around[eid] = tuple(
                e.id
                for e in self.design.elements
                if e.id != eid and _meet(b, self.scene.element_box(e.id), d)
            )
            shape = (len(self._dirs), len(self._around[eid]))
            self._pairs[eid] = np.zeros(shape, dtype=np.int16)
            self._around_set[eid] = frozenset(self._around[eid])
            self._boxes[eid] = [self.scene.element_box(o) for o in self._around[eid]]
            self._index[eid] = {o: k for k, o in enumerate(self._around[eid])}
        return self._around_set[eid]

    def _standing(self, eid: str, placed: Iterable[str]) -> NDArray[np.int64]:
        """The indices (into :meth:`around`) of the parts around ``eid`` that stand."""
        near = self.around(eid).intersection(placed)
        index = self._index[eid]
        return np.array(sorted(index[o] for o in near), dtype=np.int64)

    def ways(self, eid: str, placed: Collection[str]) -> int:
        """:meth:`free_directions` of ``eid`` with ``placed`` standing, counted up to
        :attr:`WayInConfig.narrow`; remembered by the placed parts :meth:`around` it."""
        key = (eid, self.around(eid).intersection(placed))
        if key not in self._ways:
            self._ways[key] = self.free_directions(eid, placed, limit=self.config.narrow)
        return self._ways[key]

    def wide(self, eid: str, placed: Iterable[str]) -> bool:
        """Whether ``eid`` has at least :attr:`WayInConfig.narrow` ways in with ``placed``
        standing (fewer: as good as shut in)."""
        return self.ways(eid, frozenset(placed)) >= self.config.narrow

    def stuck(
        self,
        placed: Collection[str],
        unplaced: Collection[str],
        deadline: Deadline | None = None,
    ) -> frozenset[str] | None:
        """The parts of ``unplaced`` that no order of them places each with a wide way in,
        ``placed`` standing: what :meth:`disassemble` leaves (None: the deadline passed
        first). The last 64 answers are remembered."""
        key = (frozenset(placed), frozenset(unplaced))
        if key in self._stuck:
            self._stuck.move_to_end(key)
            return self._stuck[key]
        done = self.disassemble(*key, deadline=deadline)
        if done is None:
            return None
        self._stuck[key] = done[1]
        if len(self._stuck) > 64:
            self._stuck.popitem(last=False)
        return done[1]

    def disassemble(
        self,
        placed: Collection[str],
        unplaced: Collection[str],
        deadline: Deadline | None = None,
    ) -> tuple[list[str], frozenset[str]] | None:
        """The greedy disassembly (see the module's text): the unplaced parts in the order
        they come out, each :meth:`wide` with all others standing, ``placed`` staying; and the
        parts left (stuck). Reversed, the first list is an order placing each part with a
        wide way in. None when ``deadline`` passed first (looked at between queries).

        Pass after pass; after the first only the parts around one just removed are tried
        again."""
        standing = set(placed) | set(unplaced)
        left = set(unplaced)
        todo = sorted(left)
        out: list[str] = []
        while todo:
            gone = []
            for u in todo:
                if deadline is not None and deadline.expired():
                    return None
                if u in left and self.wide(u, standing - {u}):
                    left.discard(u)
                    standing.discard(u)
                    gone.append(u)
            out += gone
            todo = sorted({v for u in gone for v in self.around(u)} & left)
        return out, frozenset(left)

    def near(self, order: Collection[str], candidates: Iterable[str]) -> list[str]:
        """Of ``candidates``, the parts whose way in the placement of ``order`` may take:
        their boxes within ``distance`` of one of the order's boxes."""
        boxes = [self.scene.element_box(e) for e in order]
        d = self.config.distance
        out = []
        for u in candidates:
            if u in order:
                continue
            b = self.scene.element_box(u)
            if any(_meet(b, o, d) for o in boxes):
                out.append(u)
        return out


def shut_in(
    way: WayIn,
    placed: frozenset[str],
    order: tuple[str, ...],
    unplaced: Iterable[str],
    deadline: Deadline | None = None,
) -> tuple[str, ...]:
    """The parts of ``unplaced`` near ``order`` that placing ``order`` would shut in: left
    fewer than :attr:`WayInConfig.narrow` ways in where they had as many with ``placed``
    standing (a part left a few of the directions is as good as shut in: its motion fails), or
    none where they had some; and, with :attr:`WayInConfig.disassembly`, those it leaves
    :meth:`~WayIn.stuck` that were not (shut in by the parts still to come, whatever their
    order) — unless ``deadline`` or :attr:`WayInConfig.seconds` passes first."""
    near = way.near(order, unplaced)
    if not near:
        return ()
    n = way.config.narrow
    after = placed | frozenset(order)
    left = {u: way.ways(u, after) for u in near}
    out = []
    for u in (u for u in near if left[u] < n):
        before = way.ways(u, placed)
        if before >= n or (left[u] == 0 < before):
            out.append(u)
    if way.config.disassembly:
        rest = frozenset(unplaced)
        budget = Deadline.after(way.config.seconds, deadline.token if deadline else None)
        if deadline is not None:
            budget = Deadline(min(budget.at, deadline.at), deadline.token)
        now = way.stuck(after, rest, budget)
        then = way.stuck(placed, rest | frozenset(order), budget) if now is not None else None
        if now is not None and then is not None:
            out += [u for u in near if u in now - then and u not in out]
    return tuple(out)
