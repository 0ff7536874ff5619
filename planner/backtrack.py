"""Going back: undoing the last steps of a run so that an element they shut in goes first.

The receding horizon (paper §IV-B) commits to each subgoal's placements and, as the paper's
§VI-A says of it, "decreases the set of feasible solutions for future decisions": a placement
may leave a later element no way into its place, or no pose at its target. The paper names
this a limitation and has no remedy for it; this planner looks back. When an element's motion
fails and the look-ahead (:class:`~planner.bounds.wayin.WayIn`) finds it all but shut in
(fewer than :attr:`~planner.config.WayInConfig.narrow` ways in), and a placement of the
last few steps did that, :func:`going_back` says to undo the steps from that placement on and
place the element first. Likewise when P_pose first fails on an element whose way in is open,
for the placement without which P_pose poses it (:func:`pose_probe`). The horizon loop
(:mod:`planner.horizon`) applies the answer within its allowance (``backtracks``,
``backtrack_depth`` and ``backtracks_per_part`` of :class:`~planner.config.HorizonConfig`),
and its ``backtrack`` event (:class:`~planner.events.Backtracked`) says which steps went and
why; :func:`urgent` keeps the elements gone back for first in line until they are placed.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Collection, Mapping, Sequence
from functools import partial

import numpy as np

from planner.bounds.pose import pose_bound
from planner.bounds.wayin import WayIn
from planner.config import PlannerConfig
from planner.deadline import Deadline
from planner.plan import Backtrack, PlanStep, failed_on
from planner.search import SearchContext, SubgoalResult, bound_problem

#: Whether an element can be posed (P_pose) with a given structure standing: how
#: :func:`going_back` finds the placement that took an element's pose when its way in is open.
PoseProbe = Callable[[str, Sequence[str]], bool]


def going_back(
    ctx: SearchContext,
    steps: Sequence[PlanStep],
    tried_on: int,
    result: SubgoalResult,
    history: Sequence[Backtrack],
    depth: int,
    *,
    per_part: int = 2,
    probe: PoseProbe | None = None,
) -> Backtrack | None:
    """Where to go back to, if anywhere, after a subgoal tried on the first ``tried_on`` steps.

    An element whose motion failed (P_pose, P_seq or the paths) is all but shut in when fewer
    than :attr:`~planner.config.WayInConfig.narrow` directions are a way in for it; the
    run goes back to just before the placement among the last ``depth`` steps that left it so,
    to the start of that step's subgoal (a failure with ways in left is not the structure's
    doing: the element waits, see :func:`planner.horizon.demoted`). A part shut in by one the
    run went back for before, which it would shut in in turn — undoing that one would only swap
    them — goes back with it to before the placement that leaves it no way in after the other.

    With ``probe``, an element whose P_pose failed for the first time (none of the steps
    before records a failed P_pose of it) and that the way-in rule does not take back — the
    robot holding it, not the element, collides at its target — goes back to just before the
    latest placement of the last ``depth`` steps without which it has both its way in and a
    pose by ``probe``. The placement that took its pose may lie several steps before the
    failure that reveals it: hence the search over the last ``depth`` steps.

    ``history``: the run's earlier backtracks; an element goes back at most ``per_part``
    times. (Failed again from where it went back to, it has its way in and its pose there:
    only the probe may then take it further back. Placed, and undone since by another's
    going back, it may need to go back again from the new state.)"""
    way = ctx.way
    if way is None:
        return None
    order = [s.element for s in steps[:tried_on]]
    gone = Counter(e for b in history for e in b.elements)  # element → times gone back for
    unposed = failed_on(steps[:tried_on], ("pose",))  # probed when their pose first failed
    keep: dict[str, tuple[int, str]] = {}  # element → (culprit step, what it took)
    partner: dict[str, str] = {}  # element → the part gone back for that it goes in with
    for u, (bound, _reason) in sorted(result.failed.items()):
        if bound not in ("pose", "seq", "paths") or u in order:
            continue
        if gone[u] >= per_part:
            continue
        lowest = max(-1, tried_on - 1 - depth)
        if not way.wide(u, order):
            near = [k for k in range(tried_on - 1, lowest, -1) if way.near([order[k]], [u])]
            for k in near:
                if way.wide(u, order[:k]):
                    c = order[k]
                    if c not in gone or way.wide(c, [*order[:k], u]):
                        keep[u] = (k, f"way in after {c}, step {k}")
                    elif gone[c] < per_part:
                        # c, gone back for, and u shut each other in: undoing c would only
                        # swap them. Both go in before the placement that shuts u in after c.
                        j = next(
                            (j for j in near if j < k and way.wide(u, [*order[:j], c])),
                            None,
                        )
                        if j is not None:
                            keep[u] = (j, f"way in after {c} and {order[j]}, step {j}")
                            partner[u] = c
                    break
        if u not in keep and bound == "pose" and probe is not None and u not in unposed:
            # Not only the parts near it: the robot holding it reaches past them. Bisected
            # (P_pose on the structure grows harder as it grows): a few P_pose, not `depth`.
            posed = _latest(partial(_posed_on, probe, way, u, order), lowest + 1, tried_on - 1)
            if posed is not None:
                keep[u] = (posed, f"pose after {order[posed]}, step {posed}")
    if not keep:
        return None
    k = min(k for k, _ in keep.values())
    while 0 < k < len(steps) and steps[k].subgoal == steps[k - 1].subgoal:
        k -= 1
    elements = sorted(set(keep) | set(partner.values()))
    culprits = ", ".join(f"{u} (no {keep[u][1]})" for u in sorted(keep))
    return Backtrack(
        keep=k,
        undone=len(steps) - k,
        elements=elements,
        reason=f"its motion failed: {culprits}; "
        f"placing {'it' if len(elements) == 1 else 'them'} first from step {k}",
    )


def _posed_on(probe: PoseProbe, way: WayIn, element: str, order: Sequence[str], k: int) -> bool:
    """Whether the element has its way in and its pose with the first k of ``order`` standing."""
    return way.wide(element, order[:k]) and probe(element, order[:k])


def _latest(holds: Callable[[int], bool], lo: int, hi: int) -> int | None:
    """The largest k in [lo, hi] for which ``holds``, if it holds up to some k and not after
    (None when it does not hold at lo)."""
    if lo > hi or not holds(lo):
        return None
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if holds(mid):
            lo = mid
        else:
            hi = mid - 1
    return lo


def urgent(
    steps: Sequence[PlanStep], backtracks: Sequence[Backtrack], skipped: Collection[str]
) -> frozenset[str]:
    """The elements the run went back for that still wait to be tried first: not placed, not
    set aside, and no geometric bound failed on them since."""
    placed = {s.element for s in steps}
    out: set[str] = set()
    for b in backtracks:
        since = failed_on(steps[b.keep :])
        out.update(e for e in b.elements if e not in placed and e not in skipped and e not in since)
    return frozenset(out)


def pose_probe(
    ctx: SearchContext, config: PlannerConfig, start: Mapping[str, np.ndarray], deadline: Deadline
) -> PoseProbe:
    """P_pose of one element on a given structure (the robots starting from ``start``)."""

    def probe(element: str, structure: Sequence[str]) -> bool:
        problem = bound_problem(ctx, structure, (element,), start)
        return pose_bound(problem, config, deadline).feasible

    return probe
