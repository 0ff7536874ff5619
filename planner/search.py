"""The multi-bound tree search for one subgoal (paper §IV-F, eq. (5)–(7), §V-D.3).

1. Expand the logic tree breadth-first (:func:`planner.logic.expand`) to action sequences that
   place n_h more elements (eq. (3)); the pick candidates are met in order of their placed
   neighbours, so the expansion meets the promising orders first.
2. Score each with P_stab (:mod:`planner.bounds.stab`): the threshold rejects orders with a
   part that touches nothing, and ranks the rest by Σψ. The expansion stops at |B'| = 20, at
   its node budget, or early by the ε rule of eq. (7), read as: once at least
   ``min_candidates`` orders are found, proceed as soon as the best is ahead of the runner-up by
   more than ε(|B'|) = ε₀ / |B'| — a clear winner early, a smaller margin as B' grows.
3. For the best orders in turn: P_pose → P_seq (with restarts, §IV-E) → the path bounds
   (P_full, then P_RRT and smoothing, §IV-F) when a path planner is given; the first order that
   passes every bound solves the subgoal. Every bound call is recorded (Table III's columns).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.bounds.base import BoundResult, BoundStatus
from planner.bounds.pose import pose_bound
from planner.bounds.seq import seq_bound
from planner.bounds.stab import StabProblem, StabResult, stab_bound
from planner.bounds.wayin import WayIn, shut_in
from planner.config import PlannerConfig, SearchConfig
from planner.deadline import Deadline
from planner.design import Design
from planner.logic import Domain, Skeleton, SymbolicState, expand
from planner.nlp.workspace import Workspace
from planner.problem import BoundProblem
from planner.stability import StaticsModel

Array = NDArray[np.float64]

#: A path planner for a skeleton whose switching configurations P_seq found: returns an
#: object with ``status``, ``reason`` and the trajectories (see :mod:`planner.paths`).
PathPlanner = Callable[[BoundProblem, BoundResult, PlannerConfig, Deadline], Any]


@dataclass(frozen=True)
class BoundCall:
    """One call of one bound (a row behind Table III)."""

    bound: str
    order: tuple[str, ...]
    status: BoundStatus
    seconds: float
    restarts: int = 0
    reason: str = ""


@dataclass(frozen=True)
class SubgoalResult:
    """The outcome of one subgoal.

    Attributes:
        status: feasible (``order`` is placed), infeasible or timeout.
        order: the elements placed, in order (empty when it failed).
        stab: P_stab's verdict on that order.
        seq: P_seq's solution (the switching configurations).
        paths: the path planner's result, or None when none was asked for.
        calls: every bound call, in order.
        candidates: |B'|, the orders P_stab let through.
        reason: why it failed, naming the element and the bound.
        failed: element → (bound, reason) for the orders that failed a geometric bound.
    """

    status: BoundStatus
    order: tuple[str, ...]
    stab: StabResult | None
    seq: BoundResult | None
    paths: Any
    calls: tuple[BoundCall, ...]
    candidates: int
    reason: str = ""
    failed: Mapping[str, tuple[str, str]] = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        """The subgoal is solved."""
        return self.status is BoundStatus.FEASIBLE

    def seconds(self, bound: str) -> float:
        """Wall time spent in one bound."""
        return sum(c.seconds for c in self.calls if c.bound == bound)


@dataclass
class SearchContext:
    """What the subgoals of one run share: the design, the domain, the compiled NLPs, the
    statics model (built once per design), the way-in look-ahead (None: off)."""

    design: Design
    domain: Domain
    workspace: Workspace
    statics: StaticsModel | None
    way: WayIn | None = None


def candidate_orders(
    ctx: SearchContext,
    placed: frozenset[str],
    held: frozenset[str],
    n_h: int,
    config: SearchConfig,
    deadline: Deadline,
    demoted: frozenset[str] = frozenset(),
) -> tuple[list[tuple[float, tuple[str, ...], StabResult]], float, int]:
    """B': the orders P_stab lets through, best first; and the seconds spent and the count of
    orders it rejected. The expansion picks the ``demoted`` elements after all others
    (:meth:`planner.logic.Domain.demoting`), so that B' holds orders without them wherever
    there are such orders."""
    t0 = time.perf_counter()
    found: list[tuple[float, tuple[str, ...], StabResult]] = []
    rejected = 0
    for sk in expand(
        ctx.domain.demoting(demoted) if demoted else ctx.domain,
        SymbolicState(placed=placed),
        n_h,
        max_skeletons=config.max_candidates,
        max_nodes=config.expansion_nodes,
    ):
        if deadline.expired():
            break
        verdict = stab_bound(
            StabProblem(ctx.design, placed, sk.elements, held, ctx.statics), config.stab, deadline
        )
        if not verdict.feasible:
            rejected += 1
            continue
        found.append((verdict.score, sk.elements, verdict))
        found.sort(key=lambda item: item[0])
        if len(found) >= max(2, config.min_candidates):
            gap = found[1][0] - found[0][0]
            if gap > config.epsilon / len(found):
                break
    return found, time.perf_counter() - t0, rejected


def solve_subgoal(
    ctx: SearchContext,
    placed: frozenset[str],
    held: frozenset[str],
    start: Mapping[str, Array],
    n_h: int,
    config: PlannerConfig,
    deadline: Deadline,
    *,
    paths: PathPlanner | None = None,
    seed: int = 0,
    demoted: frozenset[str] = frozenset(),
    urgent: frozenset[str] = frozenset(),
) -> SubgoalResult:
    """Solve one subgoal: place n_h more elements onto ``placed``; never raises for planning
    failures. ``seed`` seeds the restarts, so that a resumed run repeats a subgoal exactly.

    Orders that place an element of ``demoted`` (its motions failed in a recent subgoal, see
    :func:`planner.horizon.demoted`) are tried after the others, in their P_stab order: the
    best-scored candidate whose paths cannot be found would otherwise cost every subgoal the
    same failed P_full and P_RRT before the next candidate runs. The expansion meets them last
    too, so that B' holds the orders without them where there are any.

    Orders that place an element of ``urgent`` first (the run went back to place it, see
    :func:`planner.backtrack.going_back`) are tried before all others, demoted or not, and
    without the look-ahead's deferral; when B' holds none, the order is scored on its own."""
    search = config.search
    calls: list[BoundCall] = []
    found, stab_seconds, rejected = candidate_orders(
        ctx, placed, held, n_h, search, deadline, demoted
    )
    calls.append(
        BoundCall(
            "stab",
            (),
            BoundStatus.FEASIBLE if found else BoundStatus.INFEASIBLE,
            stab_seconds,
            reason=f"{len(found)} orders pass, {rejected} rejected",
        )
    )
    if not found:
        left = sorted(set(ctx.domain.elements) - placed)
        listed = ", ".join(left[:8]) + (" …" if len(left) > 8 else "")
        if deadline.expired():
            return SubgoalResult(
                BoundStatus.TIMEOUT,
                (),
                None,
                None,
                None,
                tuple(calls),
                0,
                "the subgoal's budget ran out in P_stab before any order passed it",
            )
        why = (
            "no order of the remaining elements passes the stability bound: each would touch "
            f"nothing that holds it (remaining: {listed})"
            if rejected
            else f"the logic's expansion found no order of {n_h} parts within its "
            f"{search.expansion_nodes} nodes (remaining: {listed})"
        )
        return SubgoalResult(BoundStatus.INFEASIBLE, (), None, None, None, tuple(calls), 0, why)
    cfg = replace(
        config,
        pose=replace(config.pose, seed=config.pose.seed + seed),
        seq=replace(config.seq, seed=config.seq.seed + seed),
    )
    failed: dict[str, tuple[str, str]] = {}
    if demoted:
        found = sorted(found, key=lambda item: any(e in demoted for e in item[1]))
    first: list[Candidate] = []
    if urgent:
        first = _urgent_orders(ctx, found, placed, held, n_h, urgent, search, deadline)
        taken = {c[1] for c in first}
        found = [item for item in found if item[1] not in taken]

    def whole() -> list[Candidate]:
        """B' without the ε rule's early stop."""
        wide = replace(search, min_candidates=search.max_candidates)
        t0 = time.perf_counter()
        out, _, _ = candidate_orders(ctx, placed, held, n_h, wide, deadline, demoted)
        calls.append(
            BoundCall(
                "stab",
                (),
                BoundStatus.FEASIBLE if out else BoundStatus.INFEASIBLE,
                time.perf_counter() - t0,
                reason=f"{len(out)} orders pass without the ε rule (B' deferred)",
            )
        )
        if demoted:
            out = sorted(out, key=lambda item: any(e in demoted for e in item[1]))
        return out

    orders = itertools.chain(
        first, _looking_ahead(ctx, found, placed, held, n_h, search, calls, deadline, whole)
    )
    for _score, order, verdict in itertools.islice(orders, search.max_attempts):
        if deadline.expired():
            break
        problem = bound_problem(ctx, placed, order, start)
        pose = pose_bound(problem, cfg, deadline)
        calls.append(_call("pose", order, pose))
        if not pose.feasible:
            failed[order[-1]] = ("pose", pose.reason)
            continue
        seq = seq_bound(problem.with_hint(pose.final_configuration()), cfg, deadline)
        calls.append(_call("seq", order, seq))
        if not seq.feasible:
            failed[order[0]] = ("seq", seq.reason)
            continue
        path_result = None
        if paths is not None:
            found_paths = False
            for restart in range(search.path_restarts + 1):
                if restart:
                    # Another P_seq solution: the hinted one's handover or approach admits no
                    # path (a gripper under the hook, an arm through the rope's side), one from
                    # a sampled base often does.
                    if deadline.expired():
                        break
                    again = seq_bound(
                        problem.with_hint(pose.final_configuration()),
                        path_restart_config(cfg, restart),
                        deadline,
                    )
                    calls.append(_call("seq", order, again))
                    if not again.feasible:
                        continue
                    seq = again
                t0 = time.perf_counter()
                path_result = paths(problem, seq, cfg, deadline)
                status = getattr(path_result, "status", BoundStatus.FEASIBLE)
                calls.append(
                    BoundCall(
                        "paths",
                        order,
                        status,
                        time.perf_counter() - t0,
                        restarts=restart,
                        reason=getattr(path_result, "reason", ""),
                    )
                )
                if status is BoundStatus.FEASIBLE:
                    found_paths = True
                    break
                failed[order[0]] = ("paths", getattr(path_result, "reason", ""))
            if not found_paths:
                continue
            failed.pop(order[0], None)
        return SubgoalResult(
            BoundStatus.FEASIBLE,
            order,
            verdict,
            seq,
            path_result,
            tuple(calls),
            len(found),
            failed=failed,
        )
    status = BoundStatus.TIMEOUT if deadline.expired() else BoundStatus.INFEASIBLE
    words = "; ".join(f"{e}: {b} — {r}" for e, (b, r) in failed.items()) or "the deadline passed"
    return SubgoalResult(
        status, (), None, None, None, tuple(calls), len(found), words, failed=failed
    )


Candidate = tuple[float, tuple[str, ...], StabResult]


def _urgent_orders(
    ctx: SearchContext,
    found: list[Candidate],
    placed: frozenset[str],
    held: frozenset[str],
    n_h: int,
    urgent: frozenset[str],
    search: SearchConfig,
    deadline: Deadline,
) -> list[Candidate]:
    """The orders that place an urgent element first, best first: B''s own, or else the best
    order with that element moved to the front, if P_stab lets it through."""
    out: list[Candidate] = []
    for u in sorted(urgent):
        mine = [item for item in found if item[1][0] == u]
        if not mine:
            rest = [e for e in found[0][1] if e != u] if found else []
            order = (u, *rest)[:n_h]
            verdict = stab_bound(
                StabProblem(ctx.design, placed, order, held, ctx.statics), search.stab, deadline
            )
            mine = [(verdict.score, order, verdict)] if verdict.feasible else []
        out += mine[:1]
    return sorted(out, key=lambda item: item[0])


def _looking_ahead(
    ctx: SearchContext,
    found: list[Candidate],
    placed: frozenset[str],
    held: frozenset[str],
    n_h: int,
    search: SearchConfig,
    calls: list[BoundCall],
    deadline: Deadline,
    more: Callable[[], list[Candidate]] | None = None,
) -> Iterator[Candidate]:
    """The candidates in the order the geometric bounds try them, looking one step ahead.

    An order whose placement would shut a nearby unplaced part in (no way in left for it,
    :func:`planner.bounds.wayin.shut_in`) goes after the orders that shut nothing in; before
    it, the order that places that part first (when P_stab lets it through and it shuts
    nothing in itself). When the two would shut each other in, waiting helps neither: both
    are tried at once, the part with the narrower way in (fewer free directions) first. The
    other deferred orders follow the rest, narrowest first. Each look-ahead is recorded as a
    ``wayin`` call.

    Before a deferred order is tried, ``more`` (if given) is asked for the orders the ε rule
    cut off (the whole B'), and those are looked at the same way: where a shell closes (a
    crown), the orders the ε rule kept may all shut a part in while one it cut off shuts
    nothing in."""
    way = ctx.way
    if way is None or not search.way_in.enabled:
        yield from found
        return
    unplaced = frozenset(ctx.domain.elements) - placed
    known = {item[1]: item for item in found}
    shut: dict[tuple[str, ...], tuple[str, ...]] = {}
    width: dict[str, int] = {}
    tried: set[tuple[str, ...]] = set()

    def shuts(order: tuple[str, ...]) -> tuple[str, ...]:
        if order not in shut:
            t0 = way.seconds
            shut[order] = shut_in(way, placed, order, unplaced - set(order), deadline)
            words = f"placing it shuts in {', '.join(shut[order])}" if shut[order] else ""
            status = BoundStatus.INFEASIBLE if shut[order] else BoundStatus.FEASIBLE
            calls.append(BoundCall("wayin", order, status, way.seconds - t0, reason=words))
        return shut[order]

    def narrow(item: Candidate) -> int:
        first = item[1][0]
        if first not in width:
            t0 = way.seconds
            width[first] = way.free_directions(first, placed, limit=None)
            calls.append(
                BoundCall(
                    "wayin",
                    item[1],
                    BoundStatus.FEASIBLE,
                    way.seconds - t0,
                    reason=f"{first}: {width[first]} of {way.config.directions} directions free",
                )
            )
        return width[first]

    def rescue(u: str, order: tuple[str, ...]) -> Candidate | None:
        """The order that places ``u`` first, if P_stab lets it through."""
        first = (u, *(e for e in order if e != u))[:n_h]
        if first not in known:
            verdict = stab_bound(
                StabProblem(ctx.design, placed, first, held, ctx.statics), search.stab, deadline
            )
            known[first] = (verdict.score, first, verdict)
        return known[first] if known[first][2].feasible else None

    late: list[Candidate] = []
    for item in _then(found, more, late, known):
        if item[1] in tried:
            continue
        if not shuts(item[1]):
            tried.add(item[1])
            yield item
            continue
        now: list[Candidate] = []
        for u in shuts(item[1]):
            other = rescue(u, item[1])
            if other is None or other[1] in tried:
                continue
            if not shuts(other[1]):
                now.append(other)
            elif set(item[1]) & set(shuts(other[1])):
                now += sorted([item, other], key=narrow)  # they shut each other in
            else:
                late.append(other)
        if item not in now:
            late.append(item)
        for c in now:
            if c[1] not in tried:
                tried.add(c[1])
                yield c
    for c in sorted(late, key=narrow) if len(late) > 1 else late:
        if c[1] not in tried:
            tried.add(c[1])
            yield c


def _then(
    found: list[Candidate],
    more: Callable[[], list[Candidate]] | None,
    late: list[Candidate],
    known: dict[tuple[str, ...], Candidate],
) -> Iterator[Candidate]:
    """``found``, then — when orders were deferred (``late``) — the new orders of ``more()``."""
    yield from found
    if more is not None and late:
        seen = {item[1] for item in found}
        extra = [item for item in more() if item[1] not in seen]
        for item in extra:
            known.setdefault(item[1], item)
        yield from extra


def path_restart_config(config: PlannerConfig, restart: int) -> PlannerConfig:
    """P_seq's settings for the ``restart``-th path restart: a sampled mobile base first, from
    a seed of its own (:attr:`SearchConfig.path_restarts`)."""
    seq = replace(config.seq, seed=config.seq.seed + 7919 * restart, sample_first=True)
    return replace(config, seq=seq)


def bound_problem(
    ctx: SearchContext, placed: Iterable[str], order: Sequence[str], start: Mapping[str, Any]
) -> BoundProblem:
    """The bounds' problem of placing ``order`` on ``placed``, the robots starting at ``start``."""
    return BoundProblem(
        ctx.design,
        frozenset(placed),
        Skeleton(tuple(order), ctx.domain.agents),
        ctx.workspace.fleet,
        ctx.workspace.scene,
        dict(start),
        None,
        ctx.workspace,
    )


def _call(bound: str, order: tuple[str, ...], r: BoundResult) -> BoundCall:
    return BoundCall(bound, order, r.status, r.wall_time, r.restarts, r.reason)
