"""The receding-horizon loop: subgoal after subgoal until every element stands (paper §IV-B,
§V-D.2, Fig. 5).

Each subgoal places n_h more elements (:func:`planner.search.solve_subgoal`), starting from the
configuration and the structure the previous one left. n_h adapts: it starts at n_max, drops
by one when a subgoal fails within its budget, and rises again after two consecutive
successes. When a subgoal fails at n_h = 1, the elements it tried are set aside with their
diagnosis (which bound, why) and the run goes on with the rest where that is physically
possible; it stops with the diagnosis when nothing that remains can be placed.

When an element's motion fails and a placement of the last few steps shut it in, the run goes
back (:mod:`planner.backtrack`): it undoes the steps from that placement on and places the
element first. The run reports its progress as events (:mod:`planner.events`).

After each solved subgoal the plan so far is a checkpoint: a run resumed from it
(:func:`run_horizon` with ``resume``) continues exactly where it stood, because each subgoal's
restarts are seeded by its index.
"""

from __future__ import annotations

import itertools
import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.backtrack import PoseProbe, going_back, pose_probe, urgent
from planner.bounds.base import BoundStatus
from planner.bounds.stab import shoring
from planner.bounds.wayin import WayIn
from planner.config import HorizonConfig, PlannerConfig
from planner.deadline import Deadline
from planner.design import Design
from planner.events import (
    Backtracked,
    Event,
    EventDict,
    Finished,
    HorizonChanged,
    Retry,
    SetAside,
    Started,
    SubgoalFailed,
    SubgoalSolved,
    SubgoalStarted,
)
from planner.logic import domain_of
from planner.nlp.workspace import Workspace
from planner.plan import (
    GEOMETRIC_BOUNDS,
    Backtrack,
    Failure,
    Plan,
    PlanStep,
    PlanSummary,
    bound_seconds,
    failed_on,
)
from planner.problem import make_problem
from planner.robots.serialize import fleet_to_dict
from planner.search import PathPlanner, SearchContext, SubgoalResult, solve_subgoal
from planner.stability import StaticsModel
from planner.steps import steps_of

log = logging.getLogger(__name__)


@dataclass
class _Run:
    placed: set[str] = field(default_factory=set)
    held: set[str] = field(default_factory=set)
    skipped: dict[str, Failure] = field(default_factory=dict)
    steps: list[PlanStep] = field(default_factory=list)
    horizon: list[int] = field(default_factory=list)
    start: dict[str, np.ndarray] = field(default_factory=dict)
    n_h: int = 1
    streak: int = 0
    subgoal: int = 0
    retries: dict[str, int] = field(default_factory=dict)
    backtracks: list[Backtrack] = field(default_factory=list)
    stalls: int = 0
    """Subgoals in a row whose budget ran out before any order reached the geometric bounds."""


def _resume(run: _Run, plan: Plan, fleet_home: Mapping[str, np.ndarray]) -> None:
    run.skipped = {f.element: f for f in plan.summary.failures}
    run.retries = dict(plan.summary.retries)
    run.backtracks = list(plan.summary.backtracks)
    run.horizon = list(plan.summary.horizon)
    _rewind(run, plan.steps, fleet_home)


def _rewind(run: _Run, steps: Sequence[PlanStep], fleet_home: Mapping[str, np.ndarray]) -> None:
    """Set the run's state to where it stood after ``steps`` (a resumed run, or one that goes
    back): what is placed and held, the next subgoal's index (its seed), n_h, and the robots'
    configurations at the end of the last step that moved them."""
    run.steps = list(steps)
    run.placed = {s.element for s in steps}
    run.held = {p for s in steps for p in s.support_parts}
    run.subgoal = (max(s.subgoal for s in steps) + 1) if steps else 0
    run.horizon = run.horizon[: len({s.subgoal for s in steps})]
    run.streak = 0
    run.start = {k: np.asarray(v, dtype=float) for k, v in fleet_home.items()}
    for step in reversed(steps):  # the last configuration of each agent
        for tr in step.trajectories:
            if tr.agent in run.start and tr.q:
                run.start[tr.agent] = np.asarray(tr.q[-1], dtype=float)
        if step.trajectories:
            break
    if run.horizon:
        run.n_h = run.horizon[-1]


def run_horizon(
    design: Design,
    config: PlannerConfig,
    *,
    on_event: Callable[[EventDict], None] | None = None,
    resume: Plan | None = None,
    deadline: Deadline | None = None,
    paths: PathPlanner | None = None,
    parameters: Mapping[str, Any] | None = None,
    robots: Mapping[str, Any] | None = None,
) -> Plan:
    """Plan the whole design, subgoal after subgoal; the plan's status says whether it is
    complete. Each event goes to ``on_event`` as its JSON object (:mod:`planner.events`).
    The run stops at ``deadline`` (its cancel token included) or after
    :attr:`HorizonConfig.t_total`, whichever comes first."""
    t_start = time.perf_counter()
    search, horizon = config.search, config.horizon

    def emit(event: Event) -> None:
        if on_event is not None:
            on_event(event.to_dict())

    overall = deadline or Deadline.never()
    if horizon.t_total < float("inf"):
        overall = Deadline(min(overall.at, time.monotonic() + horizon.t_total), overall.token)
    problem = make_problem(design, ())
    workspace: Workspace = problem.workspace
    wants_statics = search.stab.psi == "statics" or search.stab.check_statics
    statics = StaticsModel.build(design, config.stability) if wants_statics else None
    domain = domain_of(
        design, priority=lambda e, soon: -sum(n in soon for n in design.neighbors[e])
    )
    way = (
        WayIn(design, workspace.scene, workspace.meshes, search.way_in)
        if search.way_in.enabled
        else None
    )
    ctx = SearchContext(design, domain, workspace, statics, way)
    run = _Run(n_h=horizon.n_max, start=workspace.fleet.home())
    if resume is not None:
        _resume(run, resume, workspace.fleet.home())
    previous_seconds = resume.summary.planning_seconds if resume is not None else 0.0
    total = len(design.elements)
    status = "complete"
    emit(Started(parts_total=total, parts_placed=len(run.placed)))
    if way is not None and search.way_in.disassembly:
        # The look-ahead's first disassembly takes the whole structure apart (the longest of
        # its calls, growing with the design); the later ones reuse its verdicts. Done here,
        # it is counted in the run's time, not in the first subgoal's budget; a run with a time
        # limit gives it a quarter of that at most (the search then finishes it a few seconds
        # at a time).
        share = Deadline.after(
            WARM_UP_SECONDS if overall.at == float("inf") else 0.25 * overall.remaining(),
            overall.token,
        )
        way.stuck(frozenset(run.placed), frozenset(domain.elements) - run.placed, share)
    while True:
        if len(run.placed) + len(run.skipped) >= total and not _retry(run, emit):
            break
        if overall.expired():
            status = "cancelled" if overall.cancelled else "partial"
            break
        remaining = frozenset(set(domain.elements) - run.placed - set(run.skipped))
        sub_domain = domain if not run.skipped else _without(domain, run.skipped)
        ctx.domain = sub_domain
        emit(SubgoalStarted(subgoal=run.subgoal, n_h=run.n_h, parts_placed=len(run.placed)))
        budget = Deadline(min(overall.at, time.monotonic() + horizon.t_subgoal), overall.token)
        t0 = time.perf_counter()
        result = solve_subgoal(
            ctx,
            frozenset(run.placed),
            frozenset(run.held),
            run.start,
            min(run.n_h, len(remaining)),
            config,
            budget,
            paths=paths if horizon.paths else None,
            seed=run.subgoal,
            demoted=demoted(run.steps, run.subgoal),
            urgent=urgent(run.steps, run.backtracks, run.skipped),
        )
        seconds = time.perf_counter() - t0
        tried_on = len(run.steps)
        if result.feasible:
            run.stalls = 0
            steps = _steps(ctx, run, result, workspace)
            run.steps += steps
            run.placed |= set(result.order)
            run.horizon.append(run.n_h)
            run.start = _end_configuration(result, run.start)
            emit(
                SubgoalSolved(
                    subgoal=run.subgoal,
                    n_h=run.n_h,
                    seconds=seconds,
                    elapsed=previous_seconds + time.perf_counter() - t_start,
                    parts_placed=len(run.placed),
                    steps=tuple(s.model_dump() for s in steps),
                    estimate_left=_estimate(run, total, time.perf_counter() - t_start),
                )
            )
            run.subgoal += 1
            run.streak += 1
            if run.streak >= 2 and run.n_h < horizon.n_max:
                run.n_h += 1
                run.streak = 0
                emit(HorizonChanged(n_h=run.n_h, why="two subgoals in a row solved"))
            probe = pose_probe(ctx, config, run.start, overall)
            _go_back(
                ctx,
                run,
                result,
                tried_on,
                horizon,
                workspace,
                emit,
                t_start,
                previous_seconds,
                probe,
            )
            continue
        emit(SubgoalFailed(subgoal=run.subgoal, n_h=run.n_h, seconds=seconds, reason=result.reason))
        if overall.expired():
            status = "cancelled" if overall.cancelled else "partial"
            break
        probe = pose_probe(ctx, config, run.start, overall)
        if _go_back(
            ctx, run, result, tried_on, horizon, workspace, emit, t_start, previous_seconds, probe
        ):
            continue
        run.streak = 0
        if result.status is BoundStatus.TIMEOUT and not result.failed:
            # The budget ran out before any order reached the geometric bounds: nothing is
            # known against any part. A smaller horizon is a smaller search (the logic's
            # expansion and P_stab grow with n_h): try it first. At n_h = 1, try again,
            # twice; then stop, saying so.
            if run.n_h > 1:
                run.n_h -= 1
                emit(
                    HorizonChanged(
                        n_h=run.n_h,
                        why="the subgoal's budget ran out before any order reached the "
                        "geometric bounds",
                    )
                )
                continue
            run.stalls += 1
            if run.stalls <= MAX_STALLS:
                continue
            why = (
                f"subgoal {run.subgoal} ran out of its {horizon.t_subgoal:g} s "
                f"{run.stalls} times before any order reached the geometric bounds (in P_stab "
                "and the look-ahead): give the subgoals more time"
            )
            for element in sorted(remaining):
                run.skipped[element] = Failure(element=element, bound="stab", reason=why)
            status = "failed"
            break
        if run.n_h > 1:
            run.n_h -= 1
            emit(HorizonChanged(n_h=run.n_h, why="the subgoal failed within its budget"))
            continue
        before = set(run.skipped)
        newly = _set_aside(run, result, remaining)
        emit(
            SetAside(
                failures=tuple(f for k, f in run.skipped.items() if k not in before),
                elapsed=previous_seconds + time.perf_counter() - t_start,
            )
        )
        if not newly and not _retry(run, emit):
            status = "failed"
            break
    if status == "complete" and run.skipped:
        status = "partial"
    plan = _plan(
        design,
        run,
        status,
        previous_seconds + time.perf_counter() - t_start,
        parameters,
        robots if robots is not None else fleet_to_dict(workspace.fleet),
        total,
    )
    emit(Finished(status=status, parts_placed=len(run.placed)))
    return plan


def _go_back(
    ctx: SearchContext,
    run: _Run,
    result: SubgoalResult,
    tried_on: int,
    horizon: HorizonConfig,
    workspace: Workspace,
    emit: Callable[[Event], None],
    t_start: float,
    previous_seconds: float,
    probe: PoseProbe | None = None,
) -> bool:
    """Go back if :func:`going_back` says so (within the run's allowance); True if it did."""
    if len(run.backtracks) >= horizon.backtracks:
        return False
    back = going_back(
        ctx,
        run.steps,
        tried_on,
        result,
        run.backtracks,
        horizon.backtrack_depth,
        per_part=horizon.backtracks_per_part,
        probe=probe,
    )
    if back is None:
        return False
    log.info("going back %d steps: %s", back.undone, back.reason)
    run.backtracks.append(back)
    for e in back.elements:
        run.skipped.pop(e, None)
    _rewind(run, run.steps[: back.keep], workspace.fleet.home())
    emit(
        Backtracked.of(
            back,
            parts_placed=len(run.placed),
            elapsed=previous_seconds + time.perf_counter() - t_start,
        )
    )
    return True


#: How often an element set aside by a geometric bound is tried again once the rest is done
#: (the structure and the robots' start have changed by then, and a budget that ran out on a
#: busy machine may suffice the second time).
MAX_RETRIES = 1

#: Longest the look-ahead's first disassembly may take in a run without a time limit, s.
WARM_UP_SECONDS = 600.0

#: Subgoals in a row a run tries again when their budget ran out before any order reached
#: the geometric bounds, before it stops.
MAX_STALLS = 2


def _retry(run: _Run, emit: Callable[[Event], None]) -> list[str]:
    """Put the elements a geometric bound set aside back in play, once each."""
    again = [
        e
        for e, f in run.skipped.items()
        if f.bound in GEOMETRIC_BOUNDS and run.retries.get(e, 0) < MAX_RETRIES
    ]
    if not again:
        return []
    for e in again:
        run.retries[e] = run.retries.get(e, 0) + 1
    # Their dependants (set aside by P_stab because they rested on them) come back too.
    for e in [e for e, f in run.skipped.items() if e in again or f.bound == "stab"]:
        del run.skipped[e]
    emit(Retry(elements=tuple(again)))
    return again


def _without(domain: Any, skipped: Mapping[str, Failure]) -> Any:
    from dataclasses import replace

    return replace(domain, elements=tuple(e for e in domain.elements if e not in skipped))


def _set_aside(run: _Run, result: SubgoalResult, remaining: frozenset[str]) -> list[str]:
    """Set aside the elements the failed subgoal tried, with their diagnosis."""
    newly = []
    for element, (bound, reason) in result.failed.items():
        if element in remaining and element not in run.skipped:
            run.skipped[element] = Failure(element=element, bound=_bound(bound), reason=reason)
            newly.append(element)
    if not newly and not result.failed and result.reason:
        # Nothing passed P_stab: what remains rests only on elements set aside (or floats).
        aside = sorted(run.skipped)
        why = (
            "it rests only on elements that could not be placed ("
            + ", ".join(aside[:6])
            + (" …" if len(aside) > 6 else "")
            + ")"
            if aside
            else result.reason
        )
        for element in sorted(remaining):
            run.skipped[element] = Failure(element=element, bound="stab", reason=why)
        return []
    return newly


def _bound(name: str) -> Any:
    return {"paths": "full"}.get(name, name)


def _end_configuration(
    result: SubgoalResult, start: Mapping[str, np.ndarray]
) -> dict[str, np.ndarray]:
    end = result.seq.final_configuration() if result.seq is not None else None
    trajectories = getattr(result.paths, "final_configuration", None)
    if callable(trajectories):
        end = trajectories()
    return {k: np.asarray(v) for k, v in (end or start).items()}


def _steps(ctx: SearchContext, run: _Run, result: SubgoalResult, ws: Workspace) -> list[PlanStep]:
    support_parts: list[tuple[str, ...]] = []
    notes: list[str | None] = []
    standing = set(run.placed)
    assert result.stab is not None
    for k, element in enumerate(result.order):
        standing.add(element)
        if result.stab.stable[k] is False and ctx.statics is not None:
            parts, note = shoring(ctx.statics, standing, run.held, element)
            run.held |= set(parts)
            support_parts.append(parts)
            notes.append(note)
        else:
            support_parts.append(())
            notes.append(None)
        # The structure closed around the shored parts: release them once it stands alone.
        if (
            run.held
            and ctx.statics is not None
            and result.stab.stable[k] is not False
            and ctx.statics.evaluate(standing).stable
        ):
            run.held.clear()
    return steps_of(
        result,
        ws.fleet,
        subgoal=run.subgoal,
        first_order=len(run.steps),
        support_parts=support_parts,
        support_notes=notes,
        masses={e.id: e.mass for e in ws.design.elements},
    )


#: For how many subgoals an element a geometric bound failed on stays behind the other
#: candidates.
DEMOTE_SUBGOALS = 10


def demoted(steps: Sequence[PlanStep], subgoal: int) -> frozenset[str]:
    """Elements a geometric bound (:data:`~planner.plan.GEOMETRIC_BOUNDS`) failed on as
    candidates of the last :data:`DEMOTE_SUBGOALS` subgoals before ``subgoal`` (read from the
    steps' timings, so a resumed run demotes the same ones as an uninterrupted run).

    P_pose counts with the others: an element it cannot pose would otherwise stay the
    best-ranked candidate subgoal after subgoal, each spending P_pose's t_max on it."""
    recent = itertools.takewhile(
        lambda step: step.subgoal >= subgoal - DEMOTE_SUBGOALS, reversed(steps)
    )
    return frozenset(failed_on(recent))


def _estimate(run: _Run, total: int, elapsed: float) -> float:
    done = max(1, len(run.placed))
    return elapsed / done * (total - len(run.placed) - len(run.skipped))


def _plan(
    design: Design,
    run: _Run,
    status: str,
    seconds: float,
    parameters: Mapping[str, Any] | None,
    robots: Mapping[str, Any] | None,
    total: int,
) -> Plan:
    seq_calls = restarted = 0
    for step in run.steps:
        for t in step.timings:
            if t.bound == "seq":
                seq_calls += 1
                restarted += t.restarts > 0
    summary = PlanSummary(
        parts_total=total,
        parts_placed=len(run.steps),
        planning_seconds=seconds,
        construction_seconds=sum(s.duration for s in run.steps),
        subgoals=len(run.horizon),
        restarts_percent=100.0 * restarted / seq_calls if seq_calls else 0.0,
        rrt_percent=100.0 * sum(s.used_rrt for s in run.steps) / len(run.steps)
        if run.steps
        else 0.0,
        bound_seconds=bound_seconds(run.steps),
        needs_support=[s.element for s in run.steps if s.needs_support],
        failures=list(run.skipped.values()),
        horizon=run.horizon,
        retries=run.retries,
        backtracks=run.backtracks,
    )
    return Plan(
        design_name=design.name,
        design_hash=design.content_hash,
        parameters=dict(parameters or {}),
        robots=dict(robots or {}),
        steps=run.steps,
        summary=summary,
        status=status,  # type: ignore[arg-type]
    )
