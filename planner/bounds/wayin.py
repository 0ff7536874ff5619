"""The way in: can a part still be moved straight into its target past the placed ones?

A look-ahead of the search (:mod:`planner.search`), not one of the paper's bounds. A part whose
neighbours all stand before it must be set down into the gap they leave; once that gap has
closed around it, no motion of the robots reaches it. On the pavilion with ψ_neighbors the four
parts a run could not place (seg-049, -264, -346, -356) all went that way: each was placeable
(P_pose and P_seq feasible) until a neighbour's placement shut it in, after which 20 s of P_pose
restarts found no pose.

The test here is the classic one of assembly planning (a part is removable when some
translation frees it, the local and global blocking of Wilson and Latombe's non-directional
blocking graph, read straight): a part has a *way in* when, for one of ``directions`` unit
vectors spread evenly over the sphere, its mesh moved from the target along that vector by
every ``step`` up to ``distance`` stays clear of the placed parts' meshes (within the element
tolerance of :mod:`planner.scene`), of the keep-outs and of the ground. Translations only: a
part may need a turn on its way in, so having no way in is not a proof that it cannot be placed
(three of the pavilion's parts that were placed had none of 100 directions free at 0.3 m, and
2 to 4 of 1000) — the search therefore only *defers* an order that takes a nearby part's last
ways in (leaves it fewer than ``narrow``, :func:`shut_in`), it never rejects one.

The directions are a lattice, about 20° apart at 100: a way in narrower than that — a part
slid exactly along faces it touches, or straight down a well with a few millimetres to spare —
is not seen, so such a part counts as shut in already and no order is deferred on its account.

Each query of a part that has a way in usually stops at its first direction: the last free
direction found for each part is tried first.
"""

from __future__ import annotations

import time
from collections.abc import Collection, Iterable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planner.design import Design
from planner.scene import Scene
from planner.verify import ElementMeshes

Array = NDArray[np.float64]


@dataclass(frozen=True)
class WayInConfig:
    """The way-in test.

    Attributes:
        enabled: run the look-ahead at all.
        directions: unit vectors tried, spread evenly over the sphere (a Fibonacci lattice).
        distance: how far (m) the part must travel clear: beyond its neighbours' thickness and
            the gripper's reach past it, short of parts across the shell.
        step: spacing (m) of the tested poses along a direction (twice the element tolerance).
        narrow: a part with fewer free directions than this is as good as shut in: when its
            motion then fails, the run goes back to before the placement that left it so
            (:func:`planner.horizon.going_back`). On the pavilion, parts left 1 of 100 found no
            place motion (RRT-Connect, 60 s), and were placed from where they had 7 to 29.
    """

    enabled: bool = True
    directions: int = 100
    distance: float = 0.3
    step: float = 0.01
    narrow: int = 5


def sphere_directions(n: int) -> Array:
    """(n, 3) unit vectors spread evenly over the sphere (Fibonacci lattice), from nearly
    straight up to nearly straight down."""
    i = np.arange(n) + 0.5
    polar = np.arccos(1.0 - 2.0 * i / n)
    azimuth = np.pi * (1.0 + 5.0**0.5) * i
    return np.stack(
        [np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)], axis=1
    )


@dataclass(eq=False)
class WayIn:
    """Way-in queries of one design's parts in one collision world (not thread-safe).

    The scene's placed set is changed by the queries (each bound syncs it to its own problem).
    """

    design: Design
    scene: Scene
    meshes: ElementMeshes
    config: WayInConfig = field(default_factory=WayInConfig)
    seconds: float = 0.0
    """Wall time spent in queries so far."""
    _dirs: Array = field(init=False)
    _last: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._dirs = sphere_directions(self.config.directions)

    def _clear(self, eid: str, T0: Array, v: Array) -> bool:
        tol = self.scene.config.element_tolerance
        n = round(self.config.distance / self.config.step)
        for s in self.config.step * np.arange(1, n + 1):
            T = T0.copy()
            T[:3, 3] += s * v
            for c in self.scene.element_check(eid, T).collisions:
                if not c.b.startswith("element:"):
                    return False  # the ground or a keep-out
                other = c.b.split(":", 1)[1]
                T_o = self.design.element(other).T_world_element
                # The scene's hulls overlap where the parts are not convex: the meshes decide.
                if self.meshes.element_pair(eid, T, other, T_o, tol, precise=False) is not None:
                    return False
        return True

    def free_directions(self, eid: str, placed: Iterable[str], *, limit: int | None = 1) -> int:
        """How many of the directions are a way in for ``eid`` with ``placed`` standing,
        counted up to ``limit`` (the default: 1 as soon as one is, 0 when none; None: all)."""
        t0 = time.perf_counter()
        self.scene.sync(placed)
        T0 = self.design.element(eid).T_world_element
        start = self._last.get(eid, 0)
        count = 0
        for j in np.roll(np.arange(len(self._dirs)), -start):
            if self._clear(eid, T0, self._dirs[j]):
                self._last[eid] = int(j)
                count += 1
                if limit is not None and count >= limit:
                    break
        self.seconds += time.perf_counter() - t0
        return count

    def wide(self, eid: str, placed: Iterable[str]) -> bool:
        """Whether ``eid`` has at least :attr:`WayInConfig.narrow` ways in with ``placed``
        standing (fewer: as good as shut in)."""
        n = self.config.narrow
        return self.free_directions(eid, placed, limit=n) >= n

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
            if any(np.all(b[0] <= o[1] + d) and np.all(b[1] >= o[0] - d) for o in boxes):
                out.append(u)
        return out


def shut_in(
    way: WayIn, placed: frozenset[str], order: tuple[str, ...], unplaced: Iterable[str]
) -> tuple[str, ...]:
    """The parts of ``unplaced`` near ``order`` that placing ``order`` would shut in: left
    fewer than :attr:`WayInConfig.narrow` ways in where they had as many with ``placed``
    standing (a part left a few of the directions is as good as shut in: its motion fails), or
    none where they had some."""
    near = way.near(order, unplaced)
    if not near:
        return ()
    n = way.config.narrow
    after = placed | frozenset(order)
    left = {u: way.free_directions(u, after, limit=n) for u in near}
    out = []
    for u in (u for u in near if left[u] < n):
        before = way.free_directions(u, placed, limit=n)
        if before >= n or (left[u] == 0 < before):
            out.append(u)
    return tuple(out)
