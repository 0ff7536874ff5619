"""Does each partial structure stand? A rigid-block equilibrium LP of the verifier's own.

The design's contacts are data (interface polygons with their normals); the LP asks whether
contact forces at the polygons' corners can hold every placed, unsupported element against
its weight. A dry contact pushes, never pulls, within a friction pyramid whose edges are
``n ± μ u`` and ``n ± μ v`` — the pyramid around the Coulomb cone, so an LP with no solution
means no solution within the cone either: a state reported not standing does not stand. A
connected (joined) contact carries any force. Elements the file marks as supports, and the
parts a step says are held or shored from then on, stand by themselves.

The structure grows one element at a time, so :class:`Equilibrium` keeps the forces that
held the last state and asks only for a change of them near the new element (its neighbours
within k contacts, k = 1, 2, 4, … up to all of them): the old forces plus a change that
carries the new weight, every force still within its pyramid, is a proof that the new state
stands. Only when no change near it will do is the whole structure solved — whose answer is
then the verdict.

HiGHS (through scipy) solves it; the verifier does not use the planner's statics.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog
from scipy.sparse import csr_matrix

from planner.design import GROUND, Design

Array = NDArray[np.float64]
G = 9.81
#: No neighbourhood with more free elements than this is tried before the whole structure.
MAX_LOCAL = 120


def _tangents(n: Array) -> tuple[Array, Array]:
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(n, a)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


class Equilibrium:
    """The forces of a growing structure, element by element."""

    def __init__(self, design: Design, friction: float | None = None) -> None:
        """Every force column the design's contacts can carry, with its wrench on each side."""
        self.design = design
        mu = design.structure.friction if friction is None else friction
        self.index = {e.id: i for i, e in enumerate(design.elements)}
        n = len(design.elements)
        self.weight = np.zeros((n, 6))
        com = np.zeros((n, 3))
        for i, e in enumerate(design.elements):
            self.weight[i, 2] = -e.mass * G
            com[i] = e.com_world
        self.scale = max(float(np.abs(self.weight).max()), 1.0)
        self.weight /= self.scale
        a_idx, b_idx, points, dirs, contact = [], [], [], [], []
        for ci, c in enumerate((*design.contacts, *design.ground_contacts)):
            ia = self.index[c.a]
            ib = -1 if c.b == GROUND else self.index[c.b]
            for iface in c.interfaces:
                nrm = np.asarray(iface.normal, dtype=float)
                u, v = _tangents(nrm)
                if c.model == "connected":
                    ds = [nrm, -nrm, u, -u, v, -v]
                else:
                    ds = [nrm + mu * u, nrm - mu * u, nrm + mu * v, nrm - mu * v]
                for p in np.asarray(iface.polygon, dtype=float):
                    for d in ds:
                        a_idx.append(ia)
                        b_idx.append(ib)
                        points.append(p)
                        dirs.append(d)
                        contact.append(ci)
        self.a = np.asarray(a_idx, dtype=np.int64)
        self.b = np.asarray(b_idx, dtype=np.int64)
        P, D = np.asarray(points).reshape(-1, 3), np.asarray(dirs).reshape(-1, 3)
        # The force on b is +d (a pushes b away along the normal, from a into b), on a -d.
        self.on_b = np.zeros((len(D), 6))
        self.on_a = np.zeros((len(D), 6))
        if len(D):
            safe_b = np.where(self.b >= 0, self.b, 0)
            self.on_b = np.hstack([D, np.cross(P - com[safe_b], D)])
            self.on_a = -np.hstack([D, np.cross(P - com[self.a], D)])
        self.lam = np.zeros(len(D))
        self.placed = np.zeros(n, dtype=bool)
        self.free = np.zeros(n, dtype=bool)
        self.neighbours: list[set[int]] = [set() for _ in range(n)]
        for c in design.contacts:
            ia, ib = self.index[c.a], self.index[c.b]
            self.neighbours[ia].add(ib)
            self.neighbours[ib].add(ia)
        self.solves = 0

    def hold(self, eid: str) -> None:
        """From now on ``eid`` stands by itself (a support, a shore, a part held)."""
        self.free[self.index[eid]] = False

    def _active(self) -> NDArray[np.bool_]:
        return self.placed[self.a] & ((self.b < 0) | self.placed[np.maximum(self.b, 0)])

    def _residual(self, rows: NDArray[np.int64], active: NDArray[np.bool_]) -> Array:
        """(len(rows), 6) weight plus the current forces on those elements."""
        out = self.weight.copy()
        on = active & (self.lam != 0)
        np.add.at(out, self.a[on], self.lam[on, None] * self.on_a[on])
        on_b = on & (self.b >= 0)
        np.add.at(out, self.b[on_b], self.lam[on_b, None] * self.on_b[on_b])
        return out[rows]

    def _solve(self, rows: NDArray[np.int64], active: NDArray[np.bool_]) -> bool:
        """Change the forces touching ``rows`` (free elements) so that they balance; the
        forces elsewhere stay. True if that can be done."""
        inside = np.zeros(len(self.placed), dtype=bool)
        inside[rows] = True
        a_in = inside[self.a]
        b_in = (self.b >= 0) & inside[np.maximum(self.b, 0)]
        a_out_free = ~a_in & self.free[self.a]
        b_out_free = (self.b >= 0) & ~b_in & self.free[np.maximum(self.b, 0)]
        cols = np.flatnonzero(active & (a_in | b_in) & ~a_out_free & ~b_out_free)
        pos = np.full(len(self.placed), -1, dtype=np.int64)
        pos[rows] = np.arange(len(rows))
        r_i, c_i, v_i = [], [], []
        for side, W, on in ((self.a, self.on_a, a_in), (self.b, self.on_b, b_in)):
            sel = cols[on[cols]]
            base = 6 * pos[side[sel]]
            for k in range(6):
                r_i.append(base + k)
                c_i.append(np.searchsorted(cols, sel))
                v_i.append(W[sel, k])
        A = csr_matrix(
            (np.concatenate(v_i), (np.concatenate(r_i), np.concatenate(c_i))),
            shape=(6 * len(rows), len(cols)),
        )
        rhs = -self._residual(rows, active).reshape(-1)
        self.solves += 1
        res = linprog(
            np.zeros(len(cols)),
            A_eq=A,
            b_eq=rhs,
            bounds=np.stack([-self.lam[cols], np.full(len(cols), np.inf)], axis=1),
            method="highs",
        )
        if res.status != 0:
            return False
        self.lam[cols] += res.x
        np.maximum(self.lam, 0.0, out=self.lam)
        return True

    def add(self, eid: str, held: bool = False) -> tuple[bool, str]:
        """Place ``eid`` (``held``: it stands by itself); whether the structure still stands,
        and if not, why. An element that does not stand is taken as held from then on, so
        that each failure is reported once."""
        i = self.index[eid]
        self.placed[i] = True
        self.free[i] = not (held or self.design.element(eid).marked_support)
        if not self.free[i]:
            return True, ""
        active = self._active()
        if not (active & ((self.a == i) | (self.b == i))).any():
            self.free[i] = False
            return False, f"{eid!r} rests on nothing placed"
        # Neighbourhoods of 1, 2, 4, … contacts, then every free element joined to it.
        limit = 1
        while True:
            rows, whole = self._around(i, limit)
            if len(rows) > MAX_LOCAL and not whole:
                rows, whole = self._around(i, 10**9)
            if self._solve(rows, active):
                return True, ""
            if whole:  # the whole free part it joins: the verdict
                self.free[i] = False
                return False, (
                    f"no contact forces within friction hold the {len(rows)} free parts "
                    f"joined to {eid!r} against their weight (HiGHS: infeasible)"
                )
            limit *= 2

    def _around(self, i: int, hops: int) -> tuple[NDArray[np.int64], bool]:
        """Free placed elements within ``hops`` contacts of ``i``, and whether that is all
        the free elements joined to it."""
        seen, ring = {i}, {i}
        for _ in range(hops):
            ring = {
                n
                for r in ring
                for n in self.neighbours[r]
                if self.placed[n] and self.free[n] and n not in seen
            }
            if not ring:
                return np.array(sorted(seen), dtype=np.int64), True
            seen |= ring
        return np.array(sorted(seen), dtype=np.int64), False


def stands(
    design: Design,
    placed: Iterable[str],
    fixed: Collection[str] = (),
    friction: float | None = None,
) -> bool:
    """Whether the placed elements, all at once, stand with the ``fixed`` ones held."""
    eq = Equilibrium(design, friction)
    for e in placed:
        i = eq.index[e]
        eq.placed[i] = True
        eq.free[i] = e not in fixed and not design.element(e).marked_support
    rows = np.flatnonzero(eq.free)
    return len(rows) == 0 or eq._solve(rows, eq._active())
