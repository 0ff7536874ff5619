"""The paths of one skeleton in the order of §IV-F, and their conversion into plan steps.

By (5), P_RRT ≺ P_full, but P_RRT is expensive and its run time is only bounded by a budget,
while P_full answers (or fails) fast. So, as in the paper: P_full first, initialised with P_seq;
only if it is infeasible, P_RRT (eq. (4)) for the phases P_full could not solve, and a final
smoothing solve of P_full initialised from the RRT paths. A phase whose smoothing fails keeps
its RRT path (it is valid: the exact check passed it). Every subgoal records which branch
produced its path, the bounds' times and P_seq's restarts: the RRT % column of Table III.

The result converts into :class:`planner.plan.PlanStep` values (one per element) with
:func:`to_plan_steps`; :func:`make_plan` wraps steps into a :class:`planner.plan.Plan` that
embeds the fleet (:func:`planner.robots.serialize.fleet_to_dict`), so :mod:`planner.verify`
replays it.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Literal, cast

import numpy as np
from numpy.typing import NDArray

from planner.bounds.base import BoundResult, BoundStatus
from planner.bounds.full import PathCache, PathProblem, PhasePath, solve_full
from planner.bounds.rrt import solve_rrt
from planner.config import PlannerConfig
from planner.deadline import Deadline
from planner.design import Design
from planner.geometry import matrix_to_quat
from planner.logic import ELEMENT_ACTIONS
from planner.plan import (
    ActionRecord,
    Bound,
    BoundTiming,
    Holding,
    Plan,
    PlanStep,
    PlanSummary,
    Trajectory,
    bound_seconds,
)
from planner.problem import BoundProblem
from planner.robots.fleet import Fleet
from planner.robots.serialize import fleet_to_dict
from planner.timing import distinct_samples, time_path

Array = NDArray[np.float64]
log = logging.getLogger(__name__)

Branch = Literal["full", "rrt", "none"]


@dataclass(frozen=True)
class BoundRecord:
    """One bound's call for a subgoal.

    Attributes:
        bound: ``full``, ``rrt`` or ``smooth`` (P_full from the RRT paths).
        status: its answer.
        wall_time: seconds.
        cpu_time: CPU seconds.
        iterations: IPOPT iterations (NLP bounds).
        phases: the phase numbers k it ran on.
        reason: why it failed ('' when feasible).
    """

    bound: Literal["full", "rrt", "smooth"]
    status: BoundStatus
    wall_time: float
    cpu_time: float
    iterations: int
    phases: tuple[int, ...]
    reason: str = ""


@dataclass(frozen=True)
class PhaseTrajectory:
    """The final path of one phase.

    Attributes:
        path: the phase's path (``q``: agent → (m, n_dof) samples).
        t: (m,) their times from the start of the subgoal (s).
        method: ``line``, ``nlp`` (P_full), ``smooth`` (P_full from RRT) or ``rrt``.
    """

    path: PhasePath
    t: Array
    method: str


@dataclass(frozen=True)
class SubgoalPaths:
    """The paths of one subgoal (§IV-F) and how they were found.

    Attributes:
        problem: the subgoal and its P_seq solution.
        status: feasible when every phase has a path.
        reason: why not ('' when feasible).
        branch: ``full`` (P_full alone), ``rrt`` (P_RRT was needed), ``none`` (no path).
        phases: one per phase, in order (empty when infeasible).
        records: the bounds called, in order.
        seq_restarts: P_seq's restarts for this subgoal (§IV-E).
        wall_time: seconds of the path bounds.
    """

    problem: PathProblem
    status: BoundStatus
    reason: str
    branch: Branch
    phases: tuple[PhaseTrajectory, ...]
    records: tuple[BoundRecord, ...]
    seq_restarts: int
    wall_time: float

    @property
    def feasible(self) -> bool:
        """Every phase has a path."""
        return self.status is BoundStatus.FEASIBLE

    def trajectory(self) -> tuple[Array, dict[str, Array]]:
        """(N,) times and agent → (N, n_dof) joint values of the whole subgoal."""
        ts = [self.phases[0].t[:1]]
        qs: dict[str, list[Array]] = {a: [] for a in self.problem.bound.start}
        first = self.phases[0].path.q
        assert first is not None
        for a in qs:
            qs[a].append(first[a][:1])
        for p in self.phases:
            assert p.path.q is not None
            ts.append(p.t[1:])
            for a in qs:
                qs[a].append(p.path.q[a][1:])
        return np.concatenate(ts), {a: np.concatenate(v) for a, v in qs.items()}

    def switch_times(self) -> Array:
        """(K + 1,) times of the subgoal's start and of each switch."""
        return np.array([self.phases[0].t[0]] + [p.t[-1] for p in self.phases])

    @property
    def rrt_steps(self) -> tuple[int, ...]:
        """Indices (in the skeleton) of the elements whose path used the RRT branch."""
        return tuple(
            sorted(
                {(p.path.phase.k - 1) // 4 for p in self.phases if p.method in ("rrt", "smooth")}
            )
        )

    def step_trajectories(self, index: int) -> list[Trajectory]:
        """Both agents' trajectories of the skeleton's element ``index`` (its four phases),
        times from the start of its step, ``q`` in each agent's joint order."""
        t_all, q_all = self.trajectory()
        T = self.switch_times()
        t0, t1 = float(T[4 * index]), float(T[4 * index + 4])
        inside = (t_all >= t0 - 1e-9) & (t_all <= t1 + 1e-9)
        return [
            Trajectory(
                agent=a,
                t=[float(v - t0) for v in t_all[inside]],
                q=[[float(x) for x in row] for row in q_all[a][inside]],
            )
            for a in (r.name for r in self.problem.bound.fleet.robots)
        ]

    def final_configuration(self) -> dict[str, Array]:
        """agent → (n_dof,) where the subgoal ends (the next one's start)."""
        last = self.phases[-1].path.q
        assert last is not None
        return {a: v[-1].copy() for a, v in last.items()}


def _record(
    bound: Literal["full", "rrt", "smooth"], paths: Sequence[PhasePath], wall: float, cpu: float
) -> BoundRecord:
    bad = [p for p in paths if not p.feasible]
    status = BoundStatus.FEASIBLE if not bad else bad[0].status
    return BoundRecord(
        bound,
        status,
        wall,
        cpu,
        sum(p.iterations for p in paths),
        tuple(p.phase.k for p in paths),
        bad[0].reason if bad else "",
    )


def plan_paths(
    problem: BoundProblem,
    seq: BoundResult,
    config: PlannerConfig,
    deadline: Deadline,
) -> SubgoalPaths:
    """The paths of a subgoal from its P_seq solution, in the order of §IV-F, as
    ``config.paths`` says.

    The signature of :data:`planner.search.PathPlanner`. Never raises for planning failures:
    an infeasible result says which bound gave up and why.
    """
    opt = config.paths
    t0 = time.perf_counter()
    paths_problem = PathProblem(problem, seq, PathCache.of(problem))
    full = solve_full(paths_problem, config, deadline)
    records = [_record("full", full.paths, full.wall_time, full.cpu_time)]
    chosen: dict[int, tuple[PhasePath, str]] = {
        p.phase.k: (p, p.method) for p in full.paths if p.feasible
    }
    branch: Branch = "full"
    failed = [p.phase.k for p in full.paths if not p.feasible]
    tree = 0
    while failed and not deadline.expired() and tree < opt.rrt_trees:
        tree += 1
        branch = "rrt"
        rrt = solve_rrt(paths_problem, config, deadline, only=failed)
        records.append(_record("rrt", rrt.paths, rrt.wall_time, rrt.cpu_time))
        found = rrt.initial()
        failed = []
        if found:
            smooth = solve_full(
                paths_problem,
                config,
                deadline,
                only=sorted(found),
                init=found,
                steps=opt.full.smooth_steps,
            )
            records.append(_record("smooth", smooth.paths, smooth.wall_time, smooth.cpu_time))
            for p in smooth.paths:
                if p.feasible:
                    chosen[p.phase.k] = (p, "smooth")
            for k, p in rrt.usable().items():
                if k not in chosen:
                    chosen[k] = (p, "rrt")
            # A grazing path whose smoothing failed: another tree may find a better one.
            failed = [k for k in sorted(found) if k not in chosen]
    phases = paths_problem.phases
    missing = [ph.k for ph in phases if ph.k not in chosen]
    wall = time.perf_counter() - t0
    if missing:
        why = next(
            (r.reason for r in reversed(records) if r.reason),
            "the deadline passed" if deadline.expired() else "no path",
        )
        status = BoundStatus.TIMEOUT if deadline.expired() else BoundStatus.INFEASIBLE
        return SubgoalPaths(
            paths_problem, status, why, "none", (), tuple(records), seq.restarts, wall
        )
    out = []
    t_start = 0.0
    for ph in phases:
        path, method = chosen[ph.k]
        out.append(_timed(path, method, ph.holder, problem, t_start))
        t_start = float(out[-1].t[-1])
    return SubgoalPaths(
        paths_problem,
        BoundStatus.FEASIBLE,
        "",
        branch,
        tuple(out),
        tuple(records),
        seq.restarts,
        wall,
    )


def _timed(
    path: PhasePath, method: str, holder: str | None, problem: BoundProblem, t_start: float
) -> PhaseTrajectory:
    """The phase's path timed under the robots' limits (:mod:`planner.timing`), the holder
    carrying the element; repeated samples are dropped, the geometry stays as it is."""
    assert path.q is not None
    keep = distinct_samples(path.q, problem.fleet)
    q = {a: np.asarray(v)[keep] for a, v in path.q.items()}
    carried = {holder: problem.design.element(path.phase.element).mass} if holder else {}
    t = t_start + time_path(q, problem.fleet, carried)
    return PhaseTrajectory(replace(path, q=q), t, method)


# ---- plans -----------------------------------------------------------------------------------


def _quat(T: Array) -> list[float]:
    return [float(v) for v in matrix_to_quat(T[:3, :3])]


def to_plan_steps(
    paths: SubgoalPaths,
    *,
    subgoal: int = 0,
    first_order: int = 0,
    extra_timings: Sequence[BoundResult] = (),
) -> list[PlanStep]:
    """The plan steps of a solved subgoal: one per element, with both agents' trajectories
    (``q`` in each agent's joint order), the actions and holding windows, and the bounds'
    timings (``extra_timings``: earlier bounds of the subgoal, e.g. P_pose and P_seq)."""
    if not paths.feasible:
        raise ValueError(f"subgoal has no path: {paths.reason}")
    bound = paths.problem.bound
    fleet = bound.fleet
    crane, mobile = fleet.crane.name, fleet.mobile.name
    T = paths.switch_times()
    grasps = paths.problem.seq.grasps
    timings = [
        BoundTiming(
            bound=cast(Bound, r.bound),
            seconds=r.wall_time,
            outcome=r.status.value,
            restarts=r.restarts,
            reason=r.reason or None,
        )
        for r in extra_timings
    ]
    for rec in paths.records:
        timings.append(
            BoundTiming(
                bound="rrt" if rec.bound == "rrt" else "full",
                seconds=rec.wall_time,
                outcome=rec.status.value,
                reason=rec.reason
                or (
                    f"smoothing after RRT (phases {list(rec.phases)})"
                    if rec.bound == "smooth"
                    else None
                ),
            )
        )
    steps = []
    for j, eid in enumerate(bound.skeleton.elements):
        t0, t1 = float(T[4 * j]), float(T[4 * j + 4])
        trajectories = paths.step_trajectories(j)
        t_pick, t_hand, t_place = (float(T[4 * j + i]) - t0 for i in (1, 3, 4))
        G = grasps[eid]
        holding = [
            Holding(
                agent=crane,
                t_start=t_pick,
                t_end=t_hand,
                grasp_position=[float(v) for v in G[crane][:3, 3]],
                grasp_quaternion_wxyz=_quat(G[crane]),
                by="sling" if eid in paths.problem.seq.slung else "touch",
            ),
            Holding(
                agent=mobile,
                t_start=t_hand,
                t_end=t_place,
                grasp_position=[float(v) for v in G[mobile][:3, 3]],
                grasp_quaternion_wxyz=_quat(G[mobile]),
            ),
        ]
        agents = {"pick": crane, "liftUp": crane, "handover": mobile, "place": mobile}
        actions = [
            ActionRecord(
                action=a,
                agent=agents[a],
                element=eid,
                t_start=float(T[4 * j + i]) - t0,
                t_end=float(T[4 * j + i + 1]) - t0,
            )
            for i, a in enumerate(ELEMENT_ACTIONS)
        ]
        steps.append(
            PlanStep(
                order=first_order + j,
                subgoal=subgoal,
                element=eid,
                actions=actions,
                duration=t1 - t0,
                trajectories=trajectories,
                holding=holding,
                timings=timings if j == 0 else [],
                restarts=paths.seq_restarts if j == 0 else 0,
                used_rrt=j in paths.rrt_steps,
            )
        )
    return steps


def make_plan(
    design: Design,
    fleet: Fleet,
    steps: Sequence[PlanStep],
    *,
    planning_seconds: float = 0.0,
    parameters: Mapping[str, object] | None = None,
    status: Literal["complete", "partial", "failed", "cancelled"] = "partial",
) -> Plan:
    """A plan of the given steps that embeds the fleet, with the totals of Table III."""
    subgoals = sorted({s.subgoal for s in steps})
    first = {g: next(s for s in steps if s.subgoal == g) for g in subgoals}
    n = max(1, len(subgoals))
    summary = PlanSummary(
        parts_total=len(design.elements),
        parts_placed=len(steps),
        planning_seconds=planning_seconds,
        construction_seconds=float(sum(s.duration for s in steps)),
        subgoals=len(subgoals),
        restarts_percent=100.0 * sum(1 for g in subgoals if first[g].restarts > 0) / n,
        rrt_percent=100.0 * sum(1 for g in subgoals if first[g].used_rrt) / n,
        bound_seconds=bound_seconds(steps),
        horizon=[sum(1 for s in steps if s.subgoal == g) for g in subgoals],
    )
    return Plan(
        design_name=design.name,
        design_hash=design.content_hash,
        parameters=dict(parameters or {}),
        robots=fleet_to_dict(fleet),
        steps=list(steps),
        summary=summary,
        status=status,
    )
