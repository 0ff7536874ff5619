"""P_RRT: sampling-based paths between consecutive switching configurations (paper §IV-D, eq. (4)).

For each phase k of a skeleton, RRT-Connect [19] (OMPL) connects x^seq((k-1)T) to x^seq(kT) in
the configuration space of the agents that move in that phase (the others wait where they
are), with the element attached to its holder by the grasp P_seq found. Validity is the
collision world of :mod:`planner.scene` through :class:`planner.bounds.full.PathChecker` (held
elements near placed ones re-checked with their meshes); as in eq. (4) only x is constrained,
not its derivatives. The path is shortcut greedily (:func:`shortcut`: from each vertex straight
to the farthest one it sees) within a budget, then re-checked exactly: it initialises the
smoothing solve of P_full (§IV-F), which does the smoothing.

Joint coordinates are scaled so that a unit of any joint moves a point about a metre
(:func:`planner.bounds.full.joint_scale`): OMPL's metric and its motion-checking resolution are
then in metres for prismatic and revolute joints alike.

OMPL's random numbers come from one process-wide generator, seeded once (``RrtConfig.seed``)
before the first planner exists; later seeds are ignored by OMPL, so a run is reproducible
from its start, not call by call.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.bounds.base import BoundResult, BoundStatus
from planner.bounds.full import (
    FullSolution,
    PathHit,
    PathProblem,
    Phase,
    PhasePath,
    joint_scale,
    to_bound_result,
)
from planner.config import PlannerConfig, RrtConfig
from planner.deadline import Deadline

Array = NDArray[np.float64]
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class _Outcome:
    """What the OMPL adapter returns: ``exact``/``approximate``/``timeout``/…, the path
    (m, n) in scaled coordinates (None unless exact), and the validity checks it made."""

    status: str
    path: Array | None
    checks: int


def _ompl_connect(
    lower: Array,
    upper: Array,
    start: Array,
    goal: Array,
    valid: Callable[[Array], bool],
    valid_motion: Callable[[Array], bool],
    opt: RrtConfig,
    budget: float,
    stop: Callable[[], bool],
    resolution: float,
) -> _Outcome:
    """Adapter: RRT-Connect from ``start`` to ``goal`` (n,) in the box [lower, upper].

    ``valid`` answers for one state (n,), ``valid_motion`` for all states (m, n) of a motion at
    once: OMPL's motion checks go through a motion validator that hands the states it would
    check one by one (``resolution`` apart, the end included, the start not: as OMPL's
    discrete validator) to ``valid_motion`` in one call.
    """
    import ompl.base as ob
    import ompl.geometric as og
    import ompl.util as ou

    ou.setLogLevel(ou.LOG_ERROR)
    if ou.RNG.getSeed() != opt.seed:
        # Only the first call before any sampler exists takes effect (OMPL's design).
        ou.RNG.setSeed(opt.seed)
    n = len(start)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    space.setup()  # before any state is filled (STACK.md: otherwise a segfault)
    checks = [0]

    def is_valid(s: object) -> bool:
        checks[0] += 1
        x = np.array([s[i] for i in range(n)])  # type: ignore[index]
        return bool(valid(x))  # OMPL needs a Python bool, not numpy.bool_

    class Motions(ob.MotionValidator):
        # RRT-Connect asks the two-argument form; the form that also reports the last valid
        # state (``*last``) is answered without filling it in.
        def checkMotion(self, s1: object, s2: object, *last: object) -> bool:
            a = np.array([s1[i] for i in range(n)])  # type: ignore[index]
            b = np.array([s2[i] for i in range(n)])  # type: ignore[index]
            return motion(a, b)

    def motion(a: Array, b: Array) -> bool:
        m = max(1, math.ceil(float(np.linalg.norm(b - a)) / resolution))
        checks[0] += m
        return bool(valid_motion(a + (b - a) * (np.arange(1, m + 1) / m)[:, None]))

    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(is_valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(resolution / max(space.getMaximumExtent(), 1e-9))
    motions = Motions(si)
    si.setMotionValidator(motions)
    planner = og.RRTConnect(si)
    planner.setRange(opt.range)
    ss.setPlanner(planner)

    def state(x: Array) -> object:
        s = space.allocState()
        for i, v in enumerate(x):
            s[i] = float(v)
        return s

    ss.setStartAndGoalStates(state(start), state(goal))
    # The budget, or the caller's stop (a cancel or deadline), whichever comes first.
    timed = ob.timedPlannerTerminationCondition(max(budget, 1e-3))
    asked = ob.PlannerTerminationCondition(lambda: bool(stop()))
    ptc = ob.plannerOrTerminationCondition(timed, asked)
    status = ss.solve(ptc)
    kind = status.getStatus()
    if kind != ob.PlannerStatus.EXACT_SOLUTION:
        words = {
            ob.PlannerStatus.APPROXIMATE_SOLUTION: "approximate",
            ob.PlannerStatus.TIMEOUT: "timeout",
            ob.PlannerStatus.INVALID_START: "invalid start",
            ob.PlannerStatus.INVALID_GOAL: "invalid goal",
        }.get(kind, str(status))
        return _Outcome(words, None, checks[0])
    path = og.PathGeometric(ss.getSolutionPath())
    X = np.array([[s[i] for i in range(n)] for s in path.getStates()])
    if opt.simplify_time > 0 and not stop():
        X = shortcut(X, motion, time.monotonic() + opt.simplify_time)
    return _Outcome("exact", X, checks[0])


def shortcut(X: Array, motion: Callable[[Array, Array], bool], until: float) -> Array:
    """The path ``X`` (m, n) shortcut greedily: from its start straight to the farthest vertex
    the straight motion to which is valid, and on from there (the next vertex is always
    reachable: the path's own edge). Deterministic, and at most m(m-1)/2 motions, each
    checked until its first invalid state; after ``until`` (``time.monotonic()``) the rest
    of the path is kept as it is. The ends are kept."""
    out = [X[0]]
    i, last = 0, len(X) - 1
    while i < last:
        j = i + 1
        if time.monotonic() < until:
            for k in range(last, i + 1, -1):
                if motion(X[i], X[k]):
                    j = k
                    break
        out.append(X[j])
        i = j
    return np.array(out)


@dataclass(frozen=True)
class RrtSolution:
    """P_RRT of a subgoal, phase by phase.

    Attributes:
        paths: one per phase planned (``q`` holds the path's vertices, agent → (m, n_dof)).
        checks: validity checks OMPL made.
        wall_time: seconds.
        cpu_time: CPU seconds.
    """

    paths: tuple[PhasePath, ...]
    checks: int
    wall_time: float
    cpu_time: float

    @property
    def feasible(self) -> bool:
        """Every phase has a path."""
        return all(p.feasible for p in self.paths)

    def initial(self) -> dict[int, Mapping[str, Array]]:
        """Phase number k → agent → (m, n_dof) path, for the smoothing solve of P_full."""
        return {p.phase.k: p.q for p in self.paths if p.q is not None and p.feasible}

    def usable(self) -> dict[int, PhasePath]:
        """Phase number k → the RRT path that passed the exact check (usable unsmoothed)."""
        return {p.phase.k: p for p in self.paths if p.feasible and not p.hits}


def rrt_phase(
    problem: PathProblem, phase: Phase, opt: RrtConfig, stop: Callable[[], bool], budget: float
) -> tuple[PhasePath, int]:
    """Eq. (4) for one phase: RRT-Connect from q0 to q1 of the agents that move in it."""
    t0 = time.perf_counter()
    bound = problem.bound
    fleet = bound.fleet
    checker = problem.cache.checker(bound)
    bound.scene.sync(phase.placed)
    scale = joint_scale(fleet)
    moving = [fleet.robot(a) for a in phase.moving]
    # The switching configurations may sit on a limit to within the NLP's tolerance, which
    # OMPL (strict about bounds) would call an invalid start or goal.
    lower = np.concatenate([(r.lower - 1e-6) * scale[r.name] for r in moving])
    upper = np.concatenate([(r.upper + 1e-6) * scale[r.name] for r in moving])
    cuts = np.cumsum([0] + [r.n_dof for r in moving])

    def configs(X: Array) -> dict[str, Array]:
        q = {a: np.repeat(np.asarray(v, dtype=float)[None], len(X), 0) for a, v in phase.q0.items()}
        for i, r in enumerate(moving):
            q[r.name] = X[:, cuts[i] : cuts[i + 1]] / scale[r.name]
        return q

    def config(x: Array) -> dict[str, Array]:
        return {a: v[0] for a, v in configs(x[None]).items()}

    def scaled(q: Mapping[str, Array]) -> Array:
        return np.concatenate([np.asarray(q[r.name]) * scale[r.name] for r in moving])

    for end, q in (("start", phase.q0), ("goal", phase.q1)):
        if not checker.valid(phase, q):
            bad = checker.state_hits(phase, q)
            contacts = checker.contacts(phase)
            words = "; ".join(
                f"{a} hits {b} ({d * 1e3:.1f} mm)"
                for (a, b), d in bad.items()
                if (a, b) not in contacts
            )
            return (
                PhasePath(
                    phase,
                    None,
                    BoundStatus.INFEASIBLE,
                    f"{phase.label}: the {end} configuration is invalid: {words}",
                    "rrt",
                    wall_time=time.perf_counter() - t0,
                ),
                0,
            )
    checks = 0
    hits: list[PathHit] = []
    kept: tuple[dict[str, Array], list[PathHit]] = ({}, [])
    Q: dict[str, Array] = {}
    states = 0
    for resolution in (opt.resolution, opt.fine_resolution):
        left = budget - (time.perf_counter() - t0)
        if hits and (left <= 0.5 or stop()):
            break  # no time to plan again: the grazing path initialises the smoothing
        out = _ompl_connect(
            lower,
            upper,
            scaled(phase.q0),
            scaled(phase.q1),
            lambda x: checker.valid(phase, config(x)),
            lambda X: checker.valid_motion(phase, configs(X)),
            opt,
            left,
            stop,
            resolution,
        )
        checks += out.checks
        if out.path is None:
            if hits:
                break  # keep the grazing path found at the coarser resolution
            wall = time.perf_counter() - t0
            status = (
                BoundStatus.TIMEOUT
                if stop() and out.status == "timeout"
                else BoundStatus.INFEASIBLE
            )
            return (
                PhasePath(
                    phase,
                    None,
                    status,
                    f"{phase.label}: RRT-Connect found no path ({out.status} after {wall:.1f} s)",
                    "rrt",
                    wall_time=wall,
                ),
                checks,
            )
        Q = {
            a: np.repeat(np.asarray(phase.q0[a], dtype=float)[None], len(out.path), 0)
            for a in phase.q0
        }
        for i, r in enumerate(moving):
            Q[r.name] = out.path[:, cuts[i] : cuts[i + 1]] / scale[r.name]
        # The path's ends are the switching configurations exactly (the shortcuts keep them).
        for a in phase.q0:
            Q[a][0], Q[a][-1] = phase.q0[a], phase.q1[a]
        new_hits, n_states = checker.check(phase, _arc_times(Q, scale), Q, opt.check_step)
        states += n_states
        if hits and _worst(new_hits) >= _worst(hits):
            Q, new_hits = kept  # the finer path grazes no less: keep the first
        hits, kept = new_hits, (Q, new_hits)
        if not hits:
            break
    wall = time.perf_counter() - t0
    # A path OMPL found at its resolution solves eq. (4) and initialises the smoothing solve
    # even when the finer exact check finds it grazing something (``hits``); only a path
    # without hits may be used as it is.
    reason = ""
    if hits:
        worst = max(hits, key=lambda h: max(h.pairs.values(), default=0.0))
        words = "; ".join(f"{a} hits {b} ({d * 1e3:.1f} mm)" for (a, b), d in worst.pairs.items())
        reason = f"{phase.label}: the exact check finds the RRT path grazing: {words}"
    return (
        PhasePath(
            phase,
            Q,
            BoundStatus.FEASIBLE,
            reason,
            "rrt",
            states=states,
            wall_time=wall,
            hits=tuple(hits),
        ),
        checks,
    )


def _worst(hits: Sequence[PathHit]) -> float:
    """The deepest overlap (m) among a path's hits (0 for none)."""
    return max((d for h in hits for d in h.pairs.values()), default=0.0)


def _arc_times(Q: Mapping[str, Array], scale: Mapping[str, Array]) -> Array:
    """(m,) times 0 … 1 of a path's vertices in proportion to their scaled arc length."""
    X = np.concatenate([Q[a] * scale[a] for a in Q], axis=1)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(X, axis=0), axis=1))])
    return s / s[-1] if s[-1] > 0 else np.linspace(0.0, 1.0, len(s))


def solve_rrt(
    problem: PathProblem,
    config: PlannerConfig,
    deadline: Deadline,
    *,
    only: Sequence[int] | None = None,
) -> RrtSolution:
    """P_RRT phase by phase, as ``config.paths.rrt`` says (``only`` the phase numbers k
    given; default all)."""
    opt = config.paths.rrt
    t0, c0 = time.perf_counter(), time.process_time()
    end = time.monotonic() + opt.t_max

    def stop() -> bool:
        return deadline.expired() or time.monotonic() >= end

    paths, checks = [], 0
    for phase in problem.phases:
        if only is not None and phase.k not in only:
            continue
        left = min(opt.phase_time, end - time.monotonic(), deadline.remaining())
        if left <= 0:
            status = BoundStatus.TIMEOUT if deadline.expired() else BoundStatus.INFEASIBLE
            paths.append(PhasePath(phase, None, status, f"{phase.label}: no time left", "rrt"))
            continue
        path, n = rrt_phase(problem, phase, opt, stop, left)
        checks += n
        log.debug(
            "P_RRT %s: %s in %.2f s (%d checks)", phase.label, path.status.value, path.wall_time, n
        )
        paths.append(path)
    return RrtSolution(tuple(paths), checks, time.perf_counter() - t0, time.process_time() - c0)


def rrt_bound(
    problem: PathProblem,
    config: PlannerConfig,
    deadline: Deadline,
) -> BoundResult:
    """P_RRT of every phase of a subgoal; never raises for planning failures.

    ``configurations`` holds the vertices of all phases' paths: agent → (m, n_dof).
    """
    if deadline.expired():
        return BoundResult(
            "rrt", BoundStatus.TIMEOUT, "P_RRT: the deadline passed before it started"
        )
    sol = solve_rrt(problem, config, deadline)
    as_full = FullSolution(sol.paths, sol.wall_time, sol.cpu_time)
    return to_bound_result("RRT", problem, as_full)
