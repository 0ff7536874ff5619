"""Turning a solved subgoal into the plan's steps: actions, times, trajectories, grasps.

Times come from :mod:`planner.timing`: with paths, those of the paths; without (switching
configurations only), each phase is the straight line between two switching configurations,
timed rest to rest under the robots' limits. The construction-time estimate of a plan is the sum
of its steps' durations. A subgoal's bound timings are recorded on its first step, so
that the plan's per-bound totals add up to the run's (Table III).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from planner.geometry import matrix_to_quat
from planner.plan import ActionRecord, BoundTiming, Holding, PlanStep, Trajectory
from planner.robots.fleet import Fleet
from planner.timing import time_path

_AGENT: dict[str, str] = {
    "pick": "crane",
    "liftUp": "crane",
    "handover": "mobile",
    "place": "mobile",
}
_ACTIONS = ("pick", "liftUp", "handover", "place")


def phase_durations(
    configurations: Mapping[str, np.ndarray],
    fleet: Fleet,
    order: Sequence[str],
    masses: Mapping[str, float],
) -> np.ndarray:
    """(K,) duration of each straight phase between the K + 1 switching configurations of the
    elements ``order`` (four phases each), the holder carrying the element's mass (kg)."""
    holders = (None, fleet.crane.name, fleet.crane.name, fleet.mobile.name)
    out = []
    for k in range(len(next(iter(configurations.values()))) - 1):
        holder = holders[k % 4]
        carried = {holder: masses.get(order[k // 4], 0.0)} if holder else {}
        q = {a: np.asarray(v)[k : k + 2] for a, v in configurations.items()}
        out.append(float(time_path(q, fleet, carried)[-1]))
    return np.array(out)


def _bound_name(bound: str, used_rrt: bool) -> str:
    if bound == "paths":
        return "rrt" if used_rrt else "full"
    return bound


def steps_of(
    result: Any,
    fleet: Fleet,
    *,
    subgoal: int,
    first_order: int,
    support_parts: Sequence[tuple[str, ...]],
    support_notes: Sequence[str | None],
    masses: Mapping[str, float],
) -> list[PlanStep]:
    """The plan steps of a solved :class:`planner.search.SubgoalResult`; ``masses``: element
    id → kg, the load that slows a hoist."""
    seq = result.seq
    assert seq is not None and seq.configurations is not None
    configurations = {k: np.asarray(v) for k, v in seq.configurations.items()}
    agents: dict[str, str] = {str(r.role): r.name for r in fleet.robots}
    step_paths = getattr(result.paths, "step_trajectories", None)
    switch_times = getattr(result.paths, "switch_times", None)
    if callable(step_paths) and callable(switch_times):
        # The paths have their own time law: actions and holds follow their switches.
        times = np.asarray(switch_times(), dtype=float)
    else:
        durations = phase_durations(configurations, fleet, result.order, masses)
        times = np.concatenate([[0.0], np.cumsum(durations)])
    rrt_steps = set(getattr(result.paths, "rrt_steps", ()))
    steps = []
    for i, element in enumerate(result.order):
        k0, k1 = 4 * i, 4 * i + 4
        t0 = times[k0]
        actions = [
            ActionRecord(
                action=name,  # type: ignore[arg-type]
                agent=agents.get(_AGENT[name], _AGENT[name]),
                element=element,
                t_start=float(times[k0 + j] - t0),
                t_end=float(times[k0 + j + 1] - t0),
            )
            for j, name in enumerate(_ACTIONS)
        ]
        if callable(step_paths):
            trajectories = list(step_paths(i))
        else:
            trajectories = [
                Trajectory(
                    agent=agent,
                    t=[float(t - t0) for t in times[k0 : k1 + 1]],
                    q=[[float(v) for v in row] for row in q[k0 : k1 + 1]],
                )
                for agent, q in configurations.items()
            ]
        holding = []
        # The crane holds from the pick switch to the handover switch, the mobile robot from
        # the handover switch to the place switch (switch j ends phase j of the step).
        for agent_role, a, b in (("crane", 1, 3), ("mobile", 3, 4)):
            name = agents.get(agent_role, agent_role)
            T = seq.grasps.get(element, {}).get(name)
            if T is None:
                continue
            T = np.asarray(T)
            holding.append(
                Holding(
                    agent=name,
                    t_start=float(times[k0 + a] - t0),
                    t_end=float(times[k0 + b] - t0),
                    grasp_position=[float(v) for v in T[:3, 3]],
                    grasp_quaternion_wxyz=[float(v) for v in matrix_to_quat(T[:3, :3])],
                    by="sling" if agent_role == "crane" and element in seq.slung else "touch",
                )
            )
        used_rrt = i in rrt_steps
        timings = (
            [
                BoundTiming(
                    bound=_bound_name(c.bound, bool(rrt_steps)),  # type: ignore[arg-type]
                    seconds=c.seconds,
                    outcome=c.status.value,
                    restarts=c.restarts,
                    reason=c.reason or None,
                    candidate=list(c.order),
                )
                for c in result.calls
            ]
            if i == 0
            else []
        )
        stab = result.stab
        steps.append(
            PlanStep(
                order=first_order + i,
                subgoal=subgoal,
                element=element,
                actions=actions,
                duration=float(times[k1] - t0),
                trajectories=trajectories,
                holding=holding,
                psi=float(stab.psi[i]) if stab is not None and np.isfinite(stab.psi[i]) else None,
                stable=stab.stable[i] if stab is not None else None,
                needs_support=bool(support_parts[i]),
                support_note=support_notes[i],
                support_parts=list(support_parts[i]),
                timings=timings,
                restarts=sum(c.restarts for c in result.calls) if i == 0 else 0,
                used_rrt=used_rrt,
            )
        )
    return steps
