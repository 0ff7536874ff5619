"""The LP solvers of the statics (§IV-C): PIQP through CasADi, or a persistent HiGHS.

Both solve min cᵀx s.t. A x = 0, lower ≤ x ≤ upper over the whole design's matrix, where a
partial state is a mask of active columns (equilibrium.py). Two backends, because they win in
different places:

* ``piqp`` (default): CasADi's interface to PIQP, a sparse interior-point solver with a direct
  LDLᵀ factorisation. It gets only the state's rows and active columns, gravity moved to the
  right-hand side. An interior point method cannot warm start, but it solves a 1000-row RBE LP
  in tens of milliseconds where simplex needs thousands of degenerate pivots.
* ``highs``: one HiGHS instance per model keeps its basis between states (dual simplex hot
  start; only changed bounds and costs are pushed). Vertex solutions, slower on large dry
  states. HiGHS is ``highspy`` when installed, else the copy inside scipy.

PIQP has no time limit of its own: the caller checks the deadline between solves.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Literal

import casadi as ca
import numpy as np
import scipy.sparse as sp
from highspy import Highs as _Highs
from highspy import HighsLp as _HighsLp
from highspy import HighsModelStatus as _Status
from highspy import MatrixFormat as _MatrixFormat
from numpy.typing import NDArray

Array = NDArray[np.float64]
Bool = NDArray[np.bool_]

LPStatus = Literal["optimal", "infeasible", "timeout", "error"]

#: PIQP's iteration cap: the RBE LPs converge in 15–40 iterations; a problem still running at
#: 200 is (nearly) infeasible, which our always-feasible formulations should never be.
PIQP_MAX_ITER = 200


#: PIQP's tolerances (scaled units: 1 is the median element's weight). 1e-7 is a thousand
#: times below the tension tolerance of a verdict and saves a third of the iterations.
PIQP_EPS_ABS = 1e-7
PIQP_EPS_REL = 1e-8


@dataclass(frozen=True)
class LPSolution:
    """The outcome of one solve.

    Attributes:
        status: ``optimal``, ``infeasible``, ``timeout`` (time limit hit) or ``error``.
        x: (n_col,) primal values over the whole design's columns (zeros unless optimal).
        objective: cᵀx (inf unless optimal).
        iterations: simplex or interior-point iterations of this solve.
        seconds: wall time of the solve.
    """

    status: LPStatus
    x: Array
    objective: float
    iterations: int
    seconds: float


class HighsLP:
    """Persistent HiGHS over the full matrix; states differ only in column bounds and costs.

    Args:
        A: (n_row, n_col) constraint matrix; every row is an equality to zero (gravity is a
            column fixed to 1 for each free part).
    """

    def __init__(self, A: sp.csc_matrix) -> None:
        self.n_col = A.shape[1]
        self._highs: Any = _Highs()
        self._highs.setOptionValue("output_flag", False)
        # One thread: the planner runs several workers, each with its own model.
        self._highs.setOptionValue("threads", 1)
        lp = _HighsLp()
        lp.num_col_, lp.num_row_ = self.n_col, A.shape[0]
        zeros = np.zeros(self.n_col)
        lp.col_cost_, lp.col_lower_, lp.col_upper_ = zeros, zeros, zeros
        lp.row_lower_ = lp.row_upper_ = np.zeros(A.shape[0])
        A = sp.csc_matrix(A)
        lp.a_matrix_.format_ = _MatrixFormat.kColwise
        lp.a_matrix_.start_ = A.indptr.astype(np.int32)
        lp.a_matrix_.index_ = A.indices.astype(np.int32)
        lp.a_matrix_.value_ = A.data.astype(float)
        lp.a_matrix_.num_col_, lp.a_matrix_.num_row_ = self.n_col, A.shape[0]
        self._highs.passModel(lp)
        self._cost, self._lower, self._upper = zeros.copy(), zeros.copy(), zeros.copy()

    def _update(self, cost: Array, lower: Array, upper: Array) -> None:
        """Push only the columns whose bounds or cost changed since the last solve."""
        moved = np.flatnonzero((lower != self._lower) | (upper != self._upper))
        if len(moved):
            self._highs.changeColsBounds(
                len(moved), moved.astype(np.int32), lower[moved], upper[moved]
            )
            self._lower[moved], self._upper[moved] = lower[moved], upper[moved]
        priced = np.flatnonzero(cost != self._cost)
        if len(priced):
            self._highs.changeColsCost(len(priced), priced.astype(np.int32), cost[priced])
            self._cost[priced] = cost[priced]

    def solve(
        self, on: Bool, cost: Array, lower: Array, upper: Array, free: Bool, time_limit: float
    ) -> LPSolution:
        """Solve the masked LP from the current basis within ``time_limit`` seconds."""
        t0 = time.perf_counter()
        self._update(np.where(on, cost, 0.0), np.where(on, lower, 0.0), np.where(on, upper, 0.0))
        # HiGHS measures its time limit on the instance's clock, which runs across solves.
        limit = self._highs.getRunTime() + max(float(time_limit), 1e-3)
        self._highs.setOptionValue("time_limit", limit)
        self._highs.run()
        status = self._highs.getModelStatus()
        info = self._highs.getInfo()
        seconds = time.perf_counter() - t0
        iterations = int(info.simplex_iteration_count)
        if status == _Status.kOptimal:
            x = np.asarray(self._highs.getSolution().col_value, dtype=float)
            return LPSolution(
                "optimal", x, float(info.objective_function_value), iterations, seconds
            )
        if status == _Status.kInfeasible:
            kind: LPStatus = "infeasible"
        elif status in (_Status.kTimeLimit, _Status.kIterationLimit, _Status.kInterrupt):
            kind = "timeout"
        else:
            kind = "error"
        return LPSolution(kind, np.zeros(self.n_col), float("inf"), iterations, seconds)


class PiqpLP:
    """PIQP (CasADi ``conic``) on the rows of the free parts and the active columns.

    Args:
        A: (n_row, n_col) the full matrix (six rows per element).
        gravity: the columns holding each element's weight; they become the right-hand side.
        skip: columns never passed to PIQP (reactions: their rows, the fixed parts', are
            dropped instead).
    """

    def __init__(self, A: sp.csc_matrix, gravity: slice, skip: slice) -> None:
        self.A = sp.csc_matrix(A)
        self.n_col = A.shape[1]
        self.rhs = -np.asarray(self.A[:, gravity].sum(axis=1)).ravel()
        self.usable = np.ones(self.n_col, dtype=bool)
        self.usable[gravity] = False
        self.usable[skip] = False

    def solve(
        self, on: Bool, cost: Array, lower: Array, upper: Array, free: Bool, time_limit: float
    ) -> LPSolution:
        """Solve the state's LP from scratch (``time_limit`` is not enforced inside PIQP)."""
        t0 = time.perf_counter()
        cols = np.flatnonzero(on & self.usable)
        rows = (6 * np.flatnonzero(free)[:, None] + np.arange(6)).ravel()
        A = self.A[:, cols].tocsr()[rows].tocsc()
        A.sort_indices()
        pattern = ca.Sparsity(A.shape[0], A.shape[1], A.indptr.tolist(), A.indices.tolist())
        opts: dict[str, Any] = {
            "error_on_fail": False,
            "verbose": False,
            "print_problem": False,
            "piqp": {
                "verbose": False,
                "max_iter": PIQP_MAX_ITER,
                "eps_abs": PIQP_EPS_ABS,
                "eps_rel": PIQP_EPS_REL,
            },
        }
        solver = ca.conic(
            "rbe", "piqp", {"a": pattern, "h": ca.Sparsity(len(cols), len(cols))}, opts
        )
        b = self.rhs[rows]
        out = solver(
            g=cost[cols], a=ca.DM(pattern, A.data), lba=b, uba=b, lbx=lower[cols], ubx=upper[cols]
        )
        stats = solver.stats()
        seconds = time.perf_counter() - t0
        iterations = max(int(stats.get("iter_count", 0)), 0)
        if not stats.get("success", False):
            # No time limit inside PIQP, and our LPs are feasible: any failure is numerical.
            return LPSolution("error", np.zeros(self.n_col), float("inf"), iterations, seconds)
        x = np.zeros(self.n_col)
        x[cols] = np.asarray(out["x"]).ravel()
        return LPSolution("optimal", x, float(out["cost"]), iterations, seconds)
