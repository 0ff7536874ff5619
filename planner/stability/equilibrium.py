"""The equilibrium matrix of a whole design, in column blocks (paper §IV-C, ψ_statics).

Rows: six per element, the force (3) and the moment about the element's centre of mass (3)
of everything acting on it, scaled by a reference weight F and lever arm L so that the LP is
well conditioned. Every row is an equality to zero: gravity enters as a column whose value is
fixed to 1 for a free part, and a fixed part (support, or held) gets free reaction columns.
A partial state is then a choice of column bounds alone (§V-D.3's U ∪ W): the LP backends
(lp.py) take the state's rows and active columns, or keep one HiGHS instance that hot-starts
from state to state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from planner.stability.interfaces import StaticsGeometry

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]
Triplets = tuple[IntArray, IntArray, Array]


@dataclass(frozen=True, eq=False)
class Block:
    """A block of columns of the equilibrium matrix.

    Attributes:
        name: what the columns are (``dry``, ``tension``, ``connected``, ``gravity``, ...).
        A: (6 n_elements, k) scaled wrench of each column on the elements it touches.
        end_a: (k,) element index of the first body a column acts on.
        end_b: (k,) element index of the second body, -1 for the ground or when it acts on one.
        lower, upper: (k,) scaled bounds when the column is active (0 when inactive).
        contact: (k,) index of the contact the column belongs to, -1 for per-element columns.
    """

    name: str
    A: sp.csc_matrix
    end_a: IntArray
    end_b: IntArray
    lower: Array
    upper: Array
    contact: IntArray

    @property
    def size(self) -> int:
        """Number of columns."""
        return int(self.A.shape[1])


def wrench_entries(
    geom: StaticsGeometry,
    body: IntArray,
    cols: IntArray,
    point: Array,
    force: Array,
    moment: Array,
    sign: float,
) -> Triplets:
    """Matrix entries of forces (k, 3) at points (k, 3) plus pure moments (k, 3) on bodies (k,).

    Bodies -1 (the ground) get no entries. Moments are taken about each body's centre of mass
    and divided by the length scale; forces are already in units of the reference weight.
    """
    keep = body >= 0
    b, c = body[keep], cols[keep]
    f = force[keep]
    m = (np.cross(point[keep] - geom.com[b], f) + moment[keep]) / geom.length_scale
    rows = 6 * b[:, None] + np.arange(6)[None, :]
    vals = sign * np.concatenate([f, m], axis=1)
    return rows.ravel(), np.repeat(c, 6), vals.ravel()


def make_block(
    name: str,
    geom: StaticsGeometry,
    parts: list[Triplets],
    end_a: IntArray,
    end_b: IntArray,
    lower: Array,
    upper: Array,
    contact: IntArray,
) -> Block:
    """Assemble a block from entry triplets (duplicates summed)."""
    k = len(end_a)
    rows = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0, np.int64)
    cols = np.concatenate([p[1] for p in parts]) if parts else np.zeros(0, np.int64)
    vals = np.concatenate([p[2] for p in parts]) if parts else np.zeros(0)
    A = sp.csc_matrix((vals, (rows, cols)), shape=(6 * geom.n_elements, k))
    A.eliminate_zeros()
    return Block(name, A, end_a, end_b, lower, upper, contact)


def gravity_block(geom: StaticsGeometry) -> Block:
    """One column per element: its weight (-z, at the centre of mass, so no moment)."""
    n = geom.n_elements
    idx = np.arange(n)
    A = sp.csc_matrix(
        (-geom.mass / geom.mass_scale, (6 * idx + 2, idx)), shape=(6 * n, n), dtype=float
    )
    ones = np.ones(n)
    return Block("gravity", A, idx, np.full(n, -1), ones, ones, np.full(n, -1))


def reaction_block(geom: StaticsGeometry) -> Block:
    """Per element, six free identity columns: the reaction wrench when the element is fixed."""
    n = geom.n_elements
    body = np.repeat(np.arange(n), 6)
    cols = np.arange(6 * n)
    A = sp.csc_matrix((np.ones(6 * n), (6 * body + np.tile(np.arange(6), n), cols)), (6 * n, 6 * n))
    inf = np.full(6 * n, np.inf)
    return Block("reaction", A, body, np.full(6 * n, -1), -inf, inf, np.full(6 * n, -1))


def slack_block(geom: StaticsGeometry) -> Block:
    """Per element, twelve non-negative columns ±e_r on its six rows: an external wrench at
    its centre of mass whose L1 size is their sum. The ψ LP prices it heavily (it keeps every
    state feasible); the failure LP prices it at 1 (the parts it holds are the failing ones).
    """
    n = geom.n_elements
    body = np.repeat(np.arange(n), 12)
    rows = 6 * body + np.tile(np.repeat(np.arange(6), 2), n)
    vals = np.tile(np.array([1.0, -1.0]), 6 * n)
    A = sp.csc_matrix((vals, (rows, np.arange(12 * n))), shape=(6 * n, 12 * n))
    k = 12 * n
    return Block("slack", A, body, np.full(k, -1), np.zeros(k), np.full(k, np.inf), np.full(k, -1))


def support_block(geom: StaticsGeometry) -> Block:
    """Temporary support forces: at each support point, ±x, ±y, ±z, each non-negative.

    The sum of a part's columns is the L1 size of the help it needs; in the ψ LP the same
    columns are the (heavily penalised) residual that keeps every state feasible.
    """
    P = len(geom.support_owner)
    dirs = np.concatenate([np.eye(3), -np.eye(3)])[[0, 3, 1, 4, 2, 5]]  # +x -x +y -y +z -z
    force = np.tile(dirs, (P, 1))
    body = np.repeat(geom.support_owner, 6)
    point = np.repeat(geom.support_point, 6, axis=0)
    cols = np.arange(6 * P)
    parts = [wrench_entries(geom, body, cols, point, force, np.zeros_like(force), 1.0)]
    k = 6 * P
    return make_block(
        "support", geom, parts, body, np.full(k, -1), np.zeros(k), np.full(k, np.inf),
        np.full(k, -1),
    )  # fmt: skip
