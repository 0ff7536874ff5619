"""A KOMO-style NLP builder in CasADi (paper §III-A; Toussaint, KOMO, arXiv:1407.0414).

The path of (1) is discretised into ``n_phases × steps_per_phase`` waypoints; each agent has
one joint vector per waypoint (the start, waypoint 0, is a parameter). Features add costs (sums
of squares) and constraints on named rows; parameters are named blocks of one vector ``p``, so
one compiled problem serves every element of a design with the same skeleton shape (solved
again with new numbers, never rebuilt). Solved with IPOPT using CasADi's exact Hessian of the
Lagrangian (SX expressions), optionally compiled to machine code.
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
log = logging.getLogger(__name__)

#: Threads of the BLAS under IPOPT's linear solver (MUMPS). Its fronts are tens of rows: a
#: second thread only adds the hand-off, and workers waiting for it spin (``sched_yield``),
#: taking a core from the other jobs. The entry points let ``MONTAGE_BLAS_THREADS`` override
#: it (:func:`blas_threads_for`).
BLAS_THREADS = 1


def blas_threads_for(requested: int | None, openblas_set: bool) -> int | None:
    """The BLAS threads an entry point sets (:func:`set_blas_threads`) for what its host asked:
    ``requested`` (``MONTAGE_BLAS_THREADS``) if given; else None — OpenBLAS keeps the count
    it read from ``OPENBLAS_NUM_THREADS`` itself — when ``openblas_set`` (the user set that
    variable); else :data:`BLAS_THREADS`."""
    if requested is not None:
        return requested
    return None if openblas_set else BLAS_THREADS


def set_blas_threads(n: int | None) -> int | None:
    """Set the threads of CasADi's bundled OpenBLAS (the BLAS of its MUMPS), in this process;
    None leaves the count the library started with. Either way the process has chosen: its
    first NLP leaves the count alone (in a process that did not call this, it sets
    :data:`BLAS_THREADS`).

    Returns the count set, or None when the library is not there (another CasADi build) or it
    was left alone.
    """
    global _blas_set
    _blas_set = True
    if n is None:
        return None
    import ctypes

    folder = Path(ca.__file__).parent
    for name in ("libcasadi-tp-openblas.so.0", "libcasadi-tp-openblas.so"):
        if (folder / name).exists():
            try:
                lib = ctypes.CDLL(str(folder / name))
                lib.openblas_set_num_threads(int(n))
            except (OSError, AttributeError):
                return None
            return int(n)
    return None


@dataclass(frozen=True)
class AgentVars:
    """The joint variables of one agent.

    Attributes:
        name: agent name.
        lower, upper: (n_dof,) joint limits (bounds of every waypoint's variables).
        weights: (n_dof,) weights of each joint in f_path.
    """

    name: str
    lower: Array
    upper: Array
    weights: Array

    @property
    def n_dof(self) -> int:
        """Number of joints."""
        return len(self.lower)


@dataclass(frozen=True)
class Block:
    """A named slice of a packed vector: ``vec[start:start + size]`` reshaped to ``shape``."""

    name: str
    start: int
    shape: tuple[int, int]

    @property
    def size(self) -> int:
        """Number of entries."""
        return self.shape[0] * self.shape[1]

    def take(self, vec: Array) -> Array:
        """The block's entries of ``vec``, shaped (column-major, as CasADi stores them)."""
        return vec[self.start : self.start + self.size].reshape(self.shape, order="F")


@dataclass(frozen=True)
class Layout:
    """Named blocks of a packed vector (variables, parameters or constraint rows)."""

    blocks: tuple[Block, ...]

    @property
    def size(self) -> int:
        """Length of the packed vector."""
        return sum(b.size for b in self.blocks)

    def index(self) -> dict[str, Block]:
        """Blocks by name."""
        return {b.name: b for b in self.blocks}

    def pack(self, values: Mapping[str, Any], default: float = 0.0) -> Array:
        """A packed vector from named arrays (missing blocks filled with ``default``)."""
        out = np.full(self.size, default, dtype=float)
        for b in self.blocks:
            if b.name in values:
                v = np.asarray(values[b.name], dtype=float)
                if v.size == b.size:
                    v = v.reshape(b.shape, order="F")
                out[b.start : b.start + b.size] = np.broadcast_to(v, b.shape).ravel(order="F")
        return out

    def unpack(self, vec: Array) -> dict[str, Array]:
        """Named arrays of a packed vector."""
        return {b.name: b.take(vec) for b in self.blocks}


class _Stack:
    def __init__(self) -> None:
        self.syms: list[Any] = []
        self.blocks: list[Block] = []
        self.n = 0

    def add(self, name: str, shape: tuple[int, int], sym: Any) -> Any:
        if any(b.name == name for b in self.blocks):
            raise ValueError(f"block {name!r} exists")
        self.blocks.append(Block(name, self.n, shape))
        self.syms.append(ca.vec(sym))
        self.n += shape[0] * shape[1]
        return sym

    def vector(self) -> Any:
        return ca.vertcat(*self.syms) if self.syms else ca.SX(0, 1)


class KomoBuilder:
    """Collects variables, parameters, costs and constraints of one NLP."""

    def __init__(
        self,
        agents: Sequence[AgentVars],
        n_phases: int,
        steps_per_phase: int = 1,
        idle: Mapping[str, set[int]] | None = None,
    ) -> None:
        """Joint variables for waypoints 1 … n_phases·steps_per_phase; waypoint 0 is a parameter.

        ``idle`` maps an agent to the waypoints where it holds still: its joint vector there is
        the previous waypoint's (no new variables, no motion cost).
        """
        self.agents = {a.name: a for a in agents}
        self.n_phases = n_phases
        self.steps_per_phase = steps_per_phase
        self.n_steps = n_phases * steps_per_phase
        self._x = _Stack()
        self._p = _Stack()
        self._lbx: list[Array] = []
        self._ubx: list[Array] = []
        self._g: list[Any] = []
        self._g_blocks: list[Block] = []
        self._lbg: list[Array] = []
        self._ubg: list[Array] = []
        self._n_g = 0
        self._flat_rows: list[tuple[int, int]] = []
        self._f: Any = ca.SX(0)
        self._q: dict[str, list[Any]] = {}
        for a in agents:
            q0 = self.parameter(f"q0/{a.name}", (a.n_dof, 1))
            qs = [q0]
            still = (idle or {}).get(a.name, set())
            for t in range(1, self.n_steps + 1):
                if t in still:
                    qs.append(qs[-1])
                else:
                    qs.append(self.variable(f"q/{a.name}/{t}", (a.n_dof, 1), a.lower, a.upper))
            self._q[a.name] = qs
        self.idle = {a.name: frozenset((idle or {}).get(a.name, set())) for a in agents}

    def switch_step(self, k: int) -> int:
        """The waypoint of switching time kT (k = 1 … n_phases)."""
        return k * self.steps_per_phase

    def q(self, agent: str, t: int) -> Any:
        """Joint vector (n_dof, 1) of an agent at waypoint t (t = 0: the start parameter)."""
        return self._q[agent][t]

    def variable(
        self, name: str, shape: tuple[int, int], lower: Any = -math.inf, upper: Any = math.inf
    ) -> Any:
        """A block of decision variables with bounds (scalars or arrays of the block's size)."""
        sym = self._x.add(name, shape, ca.SX.sym(name, *shape))
        n = shape[0] * shape[1]
        self._lbx.append(np.broadcast_to(np.asarray(lower, dtype=float), (n,)).copy())
        self._ubx.append(np.broadcast_to(np.asarray(upper, dtype=float), (n,)).copy())
        return sym

    def parameter(self, name: str, shape: tuple[int, int]) -> Any:
        """A block of parameters (set at every solve)."""
        return self._p.add(name, shape, ca.SX.sym(name, *shape))

    def cost(self, residuals: Any, weight: float = 1.0) -> None:
        """Add ``weight · |residuals|²`` to the objective."""
        r = ca.vec(residuals)
        self._f = self._f + weight * ca.dot(r, r)

    def constrain(
        self,
        name: str,
        expr: Any,
        lower: Any = 0.0,
        upper: Any = math.inf,
        *,
        curvature: bool = True,
    ) -> None:
        """Rows ``lower <= expr <= upper`` (equality when lower == upper), named for reports.

        ``curvature=False`` leaves the rows' second derivatives out of the Hessian of the
        Lagrangian IPOPT is given (see :meth:`build`); their values and Jacobian stay exact.
        """
        e = ca.vec(expr)
        n = int(e.shape[0])
        if n == 0:
            return
        self._g.append(e)
        if not curvature:
            self._flat_rows.append((self._n_g, n))
        self._g_blocks.append(Block(name, self._n_g, (n, 1)))
        self._lbg.append(np.broadcast_to(np.asarray(lower, dtype=float), (n,)).copy())
        self._ubg.append(np.broadcast_to(np.asarray(upper, dtype=float), (n,)).copy())
        self._n_g += n

    def equal(self, name: str, expr: Any) -> None:
        """Rows ``expr == 0``."""
        self.constrain(name, expr, 0.0, 0.0)

    def path_cost(self, weight: float, order: int = 1) -> None:
        """f_path: squared joint velocities (order 1) or accelerations (order 2) over waypoints.

        Accelerations take the start at rest (q_{-1} = q_0); each joint is weighted by its
        agent's ``weights``.
        """
        for name, a in self.agents.items():
            w = np.sqrt(a.weights)
            qs = self._q[name]
            for t in range(1, self.n_steps + 1):
                if order == 1 and t in self.idle[name]:
                    continue
                if order == 1:
                    self.cost(w * (qs[t] - qs[t - 1]), weight)
                else:
                    prev2 = qs[t - 2] if t >= 2 else qs[0]
                    self.cost(w * (qs[t] - 2 * qs[t - 1] + prev2), weight)

    def x_vector(self) -> Any:
        """All decision variables, stacked as in the compiled NLP."""
        return self._x.vector()

    def p_vector(self) -> Any:
        """All parameters, stacked as in the compiled NLP."""
        return self._p.vector()

    def _hessian(self, x: Any, p: Any, g: Any) -> ca.Function | None:
        """The Hessian of the Lagrangian without the curvature of the rows added with
        ``curvature=False`` (None when every row counts: CasADi builds the exact one).

        Leaving out the curvature of inequality rows is exact where they are inactive (their
        multipliers are zero) and, where they bind, the linearisation a Gauss–Newton method such
        as KOMO's makes; IPOPT's barrier terms are not part of this matrix either way.
        """
        if not self._flat_rows:
            return None
        n_g = int(g.shape[0])
        lam_f = ca.SX.sym("lam_f")
        lam_g = ca.SX.sym("lam_g", n_g)
        weights = ca.SX(lam_g)
        for start, n in self._flat_rows:
            weights[start : start + n] = 0
        H = ca.hessian(lam_f * self._f + ca.dot(weights, g), x)[0]
        return ca.Function(
            "nlp_hess_l",
            [x, p, lam_f, lam_g],
            [ca.triu(H)],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        )

    def build(
        self,
        name: str,
        ipopt: Mapping[str, Any],
        compile_dir: Path | None = None,
        casadi: Mapping[str, Any] | None = None,
    ) -> KomoNlp:
        """Compile the NLP with IPOPT (exact Hessian, but for the rows added without
        curvature); the result is reusable across solves. ``ipopt`` are IPOPT's options,
        ``casadi`` CasADi's own options of ``nlpsol``.

        With ``compile_dir`` the NLP's functions are generated as C and compiled with the
        system's C compiler into a shared library there (named by the hash of the code, so
        a later process with the same problem loads it without compiling; a link file named
        by the hash of the NLP's definition lets it skip generating the code too): the
        evaluations then run as machine code instead of CasADi's virtual machine.
        """
        _blas_once()
        x, p = self._x.vector(), self._p.vector()
        g = ca.vertcat(*self._g) if self._g else ca.SX(0, 1)
        opts: dict[str, Any] = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "error_on_fail": False,
        }
        opts.update({f"ipopt.{k}": v for k, v in ipopt.items()})
        opts.update(casadi or {})
        t0 = time.perf_counter()
        library = None
        if compile_dir is not None:
            # A library compiled before for this very NLP: load it without building the
            # Hessian's expressions and generating the C code only to find its name.
            key = _definition_key(name, x, p, self._f, g, opts)
            library = _known_library(compile_dir, name, key)
        if library is None:
            hess = self._hessian(x, p, g)
            if hess is not None:
                opts["hess_lag"] = hess
            solver = ca.nlpsol(name, "ipopt", {"x": x, "p": p, "f": self._f, "g": g}, opts)
            if compile_dir is not None:
                library = _compiled(solver, name, compile_dir)
                if library is not None:
                    _remember_library(compile_dir, name, key, library)
        if library is not None:
            solver = ca.nlpsol(name, "ipopt", str(library), opts)
        log.debug(
            "built %s: %d vars, %d rows, %d params in %.2f s",
            name,
            x.shape[0],
            g.shape[0],
            p.shape[0],
            time.perf_counter() - t0,
        )
        return KomoNlp(
            name=name,
            solver=solver,
            x=Layout(tuple(self._x.blocks)),
            p=Layout(tuple(self._p.blocks)),
            g=Layout(tuple(self._g_blocks)),
            lbx=np.concatenate(self._lbx) if self._lbx else np.zeros(0),
            ubx=np.concatenate(self._ubx) if self._ubx else np.zeros(0),
            lbg=np.concatenate(self._lbg) if self._lbg else np.zeros(0),
            ubg=np.concatenate(self._ubg) if self._ubg else np.zeros(0),
            library=library,
            options=opts,
        )


#: Whether this process chose its BLAS threads (:func:`set_blas_threads`): a process-wide
#: setting of a C library, so a flag of the process, not of a builder.
_blas_set = False


def _blas_once() -> None:
    """:data:`BLAS_THREADS` before the first NLP of a process that chose no count itself."""
    if not _blas_set:
        log.debug("BLAS threads: %s", set_blas_threads(BLAS_THREADS))


def _definition_key(name: str, x: Any, p: Any, f: Any, g: Any, opts: Mapping[str, Any]) -> str:
    """A digest of what the compiled code depends on: the NLP's expressions (CasADi's own
    serialisation of ``(x, p) -> (f, g)``, deterministic), the solver's options and CasADi's
    version. Milliseconds, where generating the code takes seconds."""
    text = ca.Function(name, [x, p], [f, g]).serialize()
    extra = repr(sorted(opts.items())) + str(ca.CasadiMeta.version())
    return hashlib.sha256(text.encode() + extra.encode()).hexdigest()[:16]


def _known_library(directory: Path, name: str, key: str) -> Path | None:
    """The library a ``{name}_{key}.link`` file there names, if both exist."""
    link = directory / f"{name}_{key}.link"
    if not link.exists():
        return None
    library = directory / link.read_text().strip()
    return library if library.exists() else None


def _remember_library(directory: Path, name: str, key: str, library: Path) -> None:
    """Write the link from an NLP's definition key to its library (atomically)."""
    partial = directory / f".{name}_{key}.link.{os.getpid()}"
    partial.write_text(library.name + "\n")
    partial.replace(directory / f"{name}_{key}.link")


def _compiled(solver: ca.Function, name: str, directory: Path) -> Path | None:
    """The shared library of a solver's NLP functions, compiled once per distinct code."""
    directory.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        cwd = os.getcwd()
        try:
            # CasADi writes generated code into the working directory.
            os.chdir(tmp)
            solver.generate_dependencies(f"{name}.c")
        finally:
            os.chdir(cwd)
        source = Path(tmp) / f"{name}.c"
        digest = hashlib.sha256(source.read_bytes()).hexdigest()[:16]
        library = directory / f"{name}_{digest}.so"
        if library.exists():
            return library
        compiler = shutil.which("gcc") or shutil.which("cc")
        if compiler is None:
            log.warning("no C compiler found; %s runs in CasADi's virtual machine", name)
            return None
        t0 = time.perf_counter()
        partial = Path(tmp) / library.name
        subprocess.run(
            [compiler, "-fPIC", "-shared", "-O1", str(source), "-o", str(partial)],
            check=True,
            capture_output=True,
            start_new_session=True,  # a Ctrl-C meant for the planner (a cancel) spares gcc
        )
        partial.replace(library)  # atomic: a concurrent process sees all of it or none
        log.info("compiled %s in %.0f s", library.name, time.perf_counter() - t0)
        return library


@dataclass(frozen=True)
class KomoSolution:
    """The outcome of one IPOPT solve.

    Attributes:
        x: (n_x,) the iterate IPOPT returned.
        cost: objective value.
        g: (n_g,) constraint rows at x.
        violation: largest violation of any bound or row at x.
        worst: name of the constraint block with that violation.
        status: IPOPT's return status.
        iterations: IPOPT iterations.
        wall_time: seconds.
    """

    x: Array
    cost: float
    g: Array
    violation: float
    worst: str
    status: str
    iterations: int
    wall_time: float

    @property
    def converged(self) -> bool:
        """IPOPT reported an optimal or acceptable point."""
        return self.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(eq=False)
class KomoNlp:
    """A compiled NLP: the IPOPT solver and the layouts of x, p and g."""

    name: str
    solver: ca.Function
    x: Layout
    p: Layout
    g: Layout
    lbx: Array
    ubx: Array
    lbg: Array
    ubg: Array
    library: Path | None = None
    """The compiled library of the NLP's functions (None: CasADi's virtual machine)."""
    options: Mapping[str, Any] | None = None
    """The solver's options (CasADi's, ``ipopt.``-prefixed for IPOPT's)."""

    def with_options(self, ipopt: Mapping[str, Any]) -> KomoNlp:
        """The same compiled NLP under other IPOPT options (added to its own), e.g. to
        compare them side by side; only for an NLP compiled to a library."""
        if self.library is None:
            raise ValueError(f"{self.name} runs in CasADi's virtual machine: build it compiled")
        opts = dict(self.options or {}) | {f"ipopt.{k}": v for k, v in ipopt.items()}
        solver = ca.nlpsol(self.name, "ipopt", str(self.library), opts)
        return replace(self, solver=solver, options=opts)

    def solve(
        self,
        x0: Array,
        p: Array,
        should_stop: Callable[[], bool] | None = None,
        fixed: Array | None = None,
    ) -> KomoSolution:
        """Solve from ``x0`` (n_x,) with parameters ``p`` (n_p,).

        ``fixed`` (n_x,) bool marks variables held at their ``x0`` value (IPOPT removes them).
        A solve runs to IPOPT's iteration and wall-time limits (compiled into the solver);
        ``should_stop`` is asked before it starts.
        """
        t0 = time.perf_counter()
        if should_stop is not None and should_stop():
            g0 = np.zeros(len(self.lbg))
            return KomoSolution(x0, math.nan, g0, math.inf, "", "stopped", 0, 0.0)
        lbx, ubx = self.lbx, self.ubx
        x0 = np.clip(x0, lbx, ubx)
        if fixed is not None and fixed.any():
            held = np.asarray(fixed, dtype=bool)
            lbx, ubx = lbx.copy(), ubx.copy()
            lbx[held] = ubx[held] = x0[held]
        sol = self.solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg)
        wall = time.perf_counter() - t0
        try:
            stats = self.solver.stats()
            status = str(stats.get("return_status", "unknown"))
            iters = int(stats.get("iter_count", 0))
        except RuntimeError:
            status, iters = "unknown", 0
        x = np.asarray(sol["x"], dtype=float).ravel()
        g = np.asarray(sol["g"], dtype=float).ravel()
        viol, worst = self.violation(x, g, lbx, ubx)
        return KomoSolution(x, float(sol["f"]), g, viol, worst, status, iters, wall)

    def violation(
        self, x: Array, g: Array, lbx: Array | None = None, ubx: Array | None = None
    ) -> tuple[float, str]:
        """Largest bound or row violation at (x, g), and the name of its block."""
        lo = self.lbx if lbx is None else lbx
        hi = self.ubx if ubx is None else ubx
        vx = np.maximum(lo - x, x - hi)
        vg = np.maximum(self.lbg - g, g - self.ubg) if len(g) else np.zeros(0)
        worst, name = 0.0, ""
        if len(vx) and vx.max() > worst:
            i = int(vx.argmax())
            worst, name = float(vx[i]), _block_at(self.x, i)
        if len(vg) and vg.max() > worst:
            i = int(vg.argmax())
            worst, name = float(vg[i]), _block_at(self.g, i)
        return worst, name


def _block_at(layout: Layout, i: int) -> str:
    for b in layout.blocks:
        if b.start <= i < b.start + b.size:
            return b.name
    return "?"
