"""The elastic joint forces of a connected state by one sparse factorisation (§IV-C, §V-D.3).

By the principle of minimum complementary energy, joints of compliance 1/c_j² (c the capacity
of each wrench component, so a stronger joint is stiffer) share the load of a redundant
structure as argmin ½ Σ (x_j / c_j)² subject to equilibrium A x = b. Its KKT system reduces to
the stiffness matrix S = A diag(c²) Aᵀ (six rows per free part): S y = b, x = c² Aᵀ y.

Built once per design, :class:`ElasticSystem` keeps S of the whole structure with its
off-diagonal 6 × 6 blocks (one per pair of touching parts) and every joint's contribution to the
diagonal blocks of its two parts, in a fill-reducing order of the parts computed once (minimum
degree on the contact graph). A state's S is then a principal submatrix of the off-diagonal
part (a joint between two free parts is always active) plus the diagonal blocks summed over
its active joints: no matrix product per state, no ordering per state, one Cholesky-like
LU factorisation (SuperLU without pivoting, S being symmetric positive definite).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from planner.stability.equilibrium import Array, Block

Bool = NDArray[np.bool_]
IntArray = NDArray[np.int64]

#: The factorisation is accepted when the equilibrium residual is below this share of the load.
RESIDUAL_TOLERANCE = 1e-6


def _splu(S: sp.csc_matrix, order: str) -> spla.SuperLU:
    """SuperLU of an SPD matrix: symmetric mode, no pivoting (safe for SPD, 4–5× less fill)."""
    return spla.splu(S, permc_spec=order, diag_pivot_thresh=0.0, options={"SymmetricMode": True})


class ElasticSystem:
    """Stiffness matrices of connected states, assembled from per-design parts.

    Args:
        block: the connected wrench columns (six per joint, contact-major).
        caps: (6,) scaled capacities of (f_n, f_u, f_v, m_n, m_u, m_v).
        n_elements: number of elements (six rows each).
    """

    def __init__(self, block: Block, caps: Array, n_elements: int) -> None:
        self.n = n_elements
        A = sp.csc_matrix(block.A)
        self.A_T = A.T.tocsr()  # (6m, 6n): x = c² Aᵀ y as one product
        self.A = A.tocsr()
        m = block.size // 6
        self.flex = np.tile(caps**2, m)  # c²: the inverse of each component's energy weight
        self.end_a = block.end_a[0::6].copy()
        self.end_b = block.end_b[0::6].copy()
        # Per joint, its 6×6 wrench-to-row blocks on a and on b: G_a (6, 6), G_b (6, 6).
        G_a = np.zeros((m, 6, 6))
        G_b = np.zeros((m, 6, 6))
        coo = A.tocoo()
        joint, comp = coo.col // 6, coo.col % 6
        body, row = coo.row // 6, coo.row % 6
        on_a = body == self.end_a[joint]
        G_a[joint[on_a], row[on_a], comp[on_a]] = coo.data[on_a]
        G_b[joint[~on_a], row[~on_a], comp[~on_a]] = coo.data[~on_a]
        w = self.flex.reshape(m, 1, 6)
        self.K_aa = np.einsum("mrc,msc->mrs", G_a * w, G_a)  # joint's share of a's diagonal block
        self.K_bb = np.einsum("mrc,msc->mrs", G_b * w, G_b)
        K_ab = np.einsum("mrc,msc->mrs", G_a * w, G_b)
        # Fill-reducing order of the parts, once: minimum degree on the contact graph.
        pair = self.end_b >= 0
        a, b = self.end_a[pair], self.end_b[pair]
        graph = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(self.n, self.n))
        pattern = (graph + graph.T + sp.eye(self.n) * (len(a) + 1.0)).tocsc()
        order = np.argsort(_splu(pattern, "MMD_AT_PLUS_A").perm_c)  # perm_c maps new → old
        self.pos = np.empty(self.n, dtype=np.int64)
        self.pos[order] = np.arange(self.n)
        # Off-diagonal blocks of the whole structure, rows and columns in the parts' order.
        pa, pb = self.pos[a], self.pos[b]
        r = 6 * pa[:, None, None] + np.arange(6)[None, :, None]
        c = 6 * pb[:, None, None] + np.arange(6)[None, None, :]
        r, c = np.broadcast_arrays(r, c)
        vals = K_ab[pair]
        rows = np.concatenate([r.ravel(), c.ravel()])
        cols = np.concatenate([c.ravel(), r.ravel()])
        data = np.concatenate([vals.ravel(), vals.ravel()])  # S is symmetric: (b, a) = (a, b)ᵀ
        self.off = sp.csc_matrix((data, (rows, cols)), shape=(6 * self.n, 6 * self.n))

    def solve(self, free: Bool, active: Bool, rhs: Array) -> Array | None:
        """Joint wrenches (6m,) of a state, zero on inactive joints; None when S is singular.

        Args:
            free: (n,) parts that need equilibrium (their six rows are the unknowns).
            active: (m,) joints of the state.
            rhs: (6n,) minus the gravity wrench of every element's rows.
        """
        parts = np.flatnonzero(free)
        k = len(parts)
        if k == 0:
            return np.zeros(len(self.flex))
        # Position of each free part in the state's matrix: the design order restricted.
        by_pos = parts[np.argsort(self.pos[parts])]
        local = np.full(self.n + 1, -1, dtype=np.int64)  # [-1] = the ground: no rows
        local[by_pos] = np.arange(k)
        idx = (6 * self.pos[by_pos][:, None] + np.arange(6)).ravel()
        S = self.off[idx][:, idx]
        # Diagonal blocks: the sum of the active joints' shares on each free end.
        la = local[self.end_a[active]]
        lb = local[self.end_b[active]]
        end = np.concatenate([np.where(la >= 0, la, k), np.where(lb >= 0, lb, k)])  # k: dropped
        shares = np.concatenate([self.K_aa[active], self.K_bb[active]]).reshape(-1, 36)
        slot = (36 * end[:, None] + np.arange(36)).ravel()
        diag = np.bincount(slot, shares.ravel(), minlength=36 * (k + 1))[: 36 * k]
        D = sp.bsr_matrix((diag.reshape(k, 6, 6), np.arange(k), np.arange(k + 1)), (6 * k, 6 * k))
        S = (S + D.tocsc()).tocsc()
        rows = (6 * by_pos[:, None] + np.arange(6)).ravel()
        b = rhs[rows]
        try:
            y_local = _splu(S, "NATURAL").solve(b)
        except RuntimeError:  # "Factor is exactly singular": a part the joints cannot hold
            return None
        if not np.all(np.isfinite(y_local)):
            return None
        y = np.zeros(6 * self.n)
        y[rows] = y_local
        x = self.flex * (self.A_T @ y)
        x[~np.repeat(active, 6)] = 0.0
        residual = (self.A @ x)[rows] - b
        if np.linalg.norm(residual) > RESIDUAL_TOLERANCE * max(1.0, float(np.linalg.norm(b))):
            return None
        return np.asarray(x)
