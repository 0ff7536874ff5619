"""P_full of one phase (paper §III-B, initialised as §IV-F says): the straight line, the crane's
detour, else the phase NLP refined by the exact check.

Owns :func:`solve_phase` and its answer :class:`PhasePath`. When the straight line between the
two switching configurations with the rest-to-rest time law — the unconstrained minimiser of
the squared accelerations — passes the exact check, it is the solution and no NLP runs; so is
the crane's lift-over path. Otherwise the phase NLP (:mod:`planner.bounds.full.nlp`) is solved
from that guess, or from a given path (an RRT path to smooth), its slots re-planned about each
iterate (:mod:`planner.bounds.full.slots`), until the exact check accepts the path, IPOPT finds
none, or refining stops helping.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.bounds.base import BoundStatus
from planner.bounds.full.cache import PathCache
from planner.bounds.full.check import PathHit
from planner.bounds.full.constants import NEAR_FEASIBLE, STAGNATION
from planner.bounds.full.guess import _detour, joint_scale, resample, straight_path
from planner.bounds.full.phases import Phase
from planner.bounds.full.slots import _PhaseSolver
from planner.config import PlannerConfig
from planner.problem import BoundProblem

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PhasePath:
    """The path of one phase.

    Attributes:
        phase: the phase.
        q: agent → (n + 1, n_dof) waypoints from q0 to q1 (uniform in time).
        status: feasible, infeasible or timeout.
        reason: why not, in words ('' when feasible).
        method: ``line`` (the straight line passed), ``detour`` (the crane's lift-over path
            passed, :mod:`planner.bounds.detour`), ``nlp``, ``rrt`` or ``''`` (none).
        solves: IPOPT solves.
        iterations: IPOPT iterations.
        states: states the exact check tested.
        wall_time: seconds.
        hits: collisions of the last rejected path (empty when feasible).
    """

    phase: Phase
    q: Mapping[str, Array] | None
    status: BoundStatus
    reason: str = ""
    method: str = ""
    solves: int = 0
    iterations: int = 0
    states: int = 0
    wall_time: float = 0.0
    hits: tuple[PathHit, ...] = ()

    @property
    def feasible(self) -> bool:
        """A path was found."""
        return self.status is BoundStatus.FEASIBLE


def solve_phase(
    problem: BoundProblem,
    cache: PathCache,
    phase: Phase,
    config: PlannerConfig,
    stop: Callable[[], bool],
    init: Mapping[str, Array] | None = None,
    steps: int | None = None,
) -> PhasePath:
    """P_full of one phase: the straight line if it is valid, else the NLP with refinements.

    ``init`` (agent → (m, n_dof), e.g. an RRT path) is resampled to the NLP's waypoints and
    used as the initial guess instead of the straight line (§IV-F smoothing). ``steps``
    waypoints instead of ``config.paths.full.steps``.
    """
    t0 = time.perf_counter()
    opt = config.paths.full
    n = steps or opt.steps
    checker = cache.checker(problem)
    problem.scene.sync(phase.placed)
    states = 0
    t_grid = np.linspace(0.0, 1.0, n + 1)
    if init is None:
        Q = straight_path(phase, n)
        hits, states = checker.check(phase, t_grid, Q, opt.check_step, first=True)
        if not hits:
            return PhasePath(
                phase,
                Q,
                BoundStatus.FEASIBLE,
                method="line",
                states=states,
                wall_time=time.perf_counter() - t0,
            )
        lifted = _detour(problem, checker, phase, n)
        if lifted is not None:
            hits, n_states = checker.check(phase, t_grid, lifted, opt.check_step, first=True)
            states += n_states
            if not hits:
                return PhasePath(
                    phase,
                    lifted,
                    BoundStatus.FEASIBLE,
                    method="detour",
                    states=states,
                    wall_time=time.perf_counter() - t0,
                )
            Q = lifted  # a better start for the NLP than the line through the structure
    else:
        Q = resample(init, n, joint_scale(problem.fleet))
    solver = _PhaseSolver(problem, cache, phase, n, config)
    x = solver.pack(Q)
    forced: dict[tuple[int, str], set[tuple[str, str]]] = {}
    solves = iterations = 0
    last_hits: list[PathHit] = []
    previous: dict[tuple[str, str], float] = {}
    for _ in range(opt.max_refinements + 1):
        if stop():
            return PhasePath(
                phase,
                None,
                BoundStatus.TIMEOUT,
                f"{phase.label}: stopped",
                "nlp",
                solves,
                iterations,
                states,
                time.perf_counter() - t0,
            )
        # The planes of the rows come from the nearest points of the current iterate: each
        # solve moves the path, the next re-plans them there (a sequence of convex-ish NLPs).
        p, fixed = solver.slots(x, forced)
        sol = solver.nlp.komo.solve(x, p, stop, fixed)
        solves += 1
        iterations += sol.iterations
        if sol.violation > max(10 * opt.ipopt_tol, NEAR_FEASIBLE):
            return PhasePath(
                phase,
                solver.unpack(sol.x),
                BoundStatus.INFEASIBLE,
                f"{phase.label}: the NLP found no feasible path (IPOPT {sol.status}; rows "
                f"{sol.worst} violated by {sol.violation:.3g})",
                "nlp",
                solves,
                iterations,
                states,
                time.perf_counter() - t0,
            )
        x = sol.x
        Q = solver.unpack(x)
        last_hits, n_states = checker.check(phase, t_grid, Q, opt.check_step)
        states += n_states
        if not last_hits:
            return PhasePath(
                phase,
                Q,
                BoundStatus.FEASIBLE,
                "",
                "nlp",
                solves,
                iterations,
                states,
                time.perf_counter() - t0,
            )
        depth: dict[tuple[str, str], float] = {}
        for h in last_hits:  # each pair's deepest point along the path
            for pair, d in h.pairs.items():
                depth[pair] = max(depth.get(pair, 0.0), d)
        if (
            previous
            and depth.keys() <= previous.keys()
            and all(d > STAGNATION * previous[pair] for pair, d in depth.items())
        ):
            break  # forcing those pairs did not move the path off them: a re-solve won't
        previous = depth
        solver.force(last_hits, 1.0, forced)
    worst = max(last_hits, key=lambda h: max(h.pairs.values(), default=0.0))
    words = "; ".join(f"{a} hits {b} ({d * 1e3:.1f} mm)" for (a, b), d in worst.pairs.items())
    return PhasePath(
        phase,
        Q,
        BoundStatus.INFEASIBLE,
        f"{phase.label}: the exact check rejects the path at {worst.time:.2f} of the phase: "
        f"{words}",
        "nlp",
        solves,
        iterations,
        states,
        time.perf_counter() - t0,
        tuple(last_hits),
    )
