"""The path bound P_full as the planner calls it (paper §III-B; §IV-F: after P_seq, before
P_RRT, whose paths it smooths).

Owns :class:`PathProblem` (a subgoal and its P_seq solution), :class:`FullSolution` (its phases'
paths), :func:`solve_full` (phase by phase, within ``t_max``), :func:`full_bound` (as a
:class:`planner.bounds.base.BoundResult`; never raises for planning failures) and
:func:`to_bound_result` (shared with P_RRT).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planner.bounds.base import BoundFailure, BoundResult, BoundStatus
from planner.bounds.full.cache import PathCache
from planner.bounds.full.phases import Phase, phases_of
from planner.bounds.full.solver import PhasePath, solve_phase
from planner.config import PlannerConfig
from planner.deadline import Deadline
from planner.problem import BoundProblem
from planner.scene import Collision

Array = NDArray[np.float64]
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PathProblem:
    """The input of the path bounds: a subgoal and its P_seq solution.

    Attributes:
        bound: the subgoal (design, placed, skeleton, fleet, scene, start).
        seq: a feasible P_seq solution (the switching configurations x^seq and grasps).
        cache: compiled phase NLPs and meshes shared by the subgoals of a run.
    """

    bound: BoundProblem
    seq: BoundResult
    cache: PathCache = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.cache is None:
            object.__setattr__(self, "cache", PathCache.of(self.bound))

    @property
    def phases(self) -> tuple[Phase, ...]:
        """The K phases."""
        return phases_of(self.bound, self.seq)


@dataclass(frozen=True)
class FullSolution:
    """P_full of a subgoal, phase by phase.

    Attributes:
        paths: one per phase solved (in phase order).
        wall_time: seconds.
        cpu_time: CPU seconds of this process.
    """

    paths: tuple[PhasePath, ...]
    wall_time: float
    cpu_time: float

    @property
    def feasible(self) -> bool:
        """Every phase has a path."""
        return all(p.feasible for p in self.paths)


def solve_full(
    problem: PathProblem,
    config: PlannerConfig,
    deadline: Deadline,
    *,
    only: Sequence[int] | None = None,
    init: Mapping[int, Mapping[str, Array]] | None = None,
    steps: int | None = None,
) -> FullSolution:
    """P_full phase by phase, as ``config.paths.full`` says: ``only`` the given phase numbers k
    (default all); ``init`` maps k to an initial path (agent → (m, n_dof)) to start from
    instead of the straight line; ``steps`` waypoints per phase instead of its ``steps``."""
    opt = config.paths.full
    t0, c0 = time.perf_counter(), time.process_time()
    budget = time.monotonic() + opt.t_max

    def stop() -> bool:
        return deadline.expired() or time.monotonic() >= budget

    out = []
    for phase in problem.phases:
        if only is not None and phase.k not in only:
            continue
        start = None if init is None else init.get(phase.k)
        if stop():
            status = BoundStatus.TIMEOUT if deadline.expired() else BoundStatus.INFEASIBLE
            out.append(PhasePath(phase, None, status, f"{phase.label}: no time left (t_max)"))
            continue
        path = solve_phase(problem.bound, problem.cache, phase, config, stop, start, steps)
        if path.status is BoundStatus.TIMEOUT and not deadline.expired():
            path = PhasePath(
                phase,
                path.q,
                BoundStatus.INFEASIBLE,
                f"{phase.label}: t_max = {opt.t_max:g} s ran out",
                path.method,
                path.solves,
                path.iterations,
                path.states,
                path.wall_time,
            )
        log.debug(
            "P_full %s: %s %s %.0f ms",
            phase.label,
            path.status.value,
            path.method,
            path.wall_time * 1e3,
        )
        out.append(path)
    return FullSolution(tuple(out), time.perf_counter() - t0, time.process_time() - c0)


def full_bound(
    problem: PathProblem,
    config: PlannerConfig,
    deadline: Deadline,
) -> BoundResult:
    """P_full of a subgoal from its P_seq solution; never raises for planning failures.

    ``configurations`` holds the whole path: agent → (K n_t + 1, n_dof), the start and n_t
    waypoints per phase; ``waypoints`` labels them.
    """
    if deadline.expired():
        return BoundResult(
            "full", BoundStatus.TIMEOUT, "P_full: the deadline passed before it started"
        )
    return to_bound_result("full", problem, solve_full(problem, config, deadline))


def to_bound_result(bound: str, problem: PathProblem, sol: FullSolution) -> BoundResult:
    """A phase-by-phase solution as a :class:`BoundResult` (the path concatenated)."""
    iterations = sum(p.iterations for p in sol.paths)
    solves = sum(p.solves for p in sol.paths)
    if not sol.feasible:
        bad = next(p for p in sol.paths if not p.feasible)
        hit = bad.hits[0] if bad.hits else None
        collisions = tuple(
            Collision(a, b, -d, np.zeros(3), np.zeros(3))
            for (a, b), d in (hit.pairs.items() if hit else ())
            if a != "limits"
        )
        return BoundResult(
            bound,
            bad.status,
            f"P_{bound}: {bad.reason}",
            iterations=iterations,
            attempts=solves,
            wall_time=sol.wall_time,
            cpu_time=sol.cpu_time,
            failure=BoundFailure(
                element=bad.phase.element,
                action=bad.phase.action,
                waypoint=bad.phase.k,
                configuration=dict(bad.phase.q1),
                collisions=collisions,
            ),
        )
    names = list(sol.paths[0].phase.q0)
    first = sol.paths[0].q
    assert first is not None
    rows: dict[str, list[Array]] = {a: [first[a][:1]] for a in names}
    labels = ["start"]
    for p in sol.paths:
        assert p.q is not None
        n = len(p.q[names[0]]) - 1
        for a in names:
            rows[a].append(p.q[a][1:])
        labels += [f"{p.phase.label} {i}/{n}" for i in range(1, n + 1)]
    return BoundResult(
        bound,
        BoundStatus.FEASIBLE,
        "",
        configurations={a: np.concatenate(v) for a, v in rows.items()},
        waypoints=tuple(labels),
        grasps=problem.seq.grasps,
        attempts=solves,
        iterations=iterations,
        wall_time=sol.wall_time,
        cpu_time=sol.cpu_time,
    )
