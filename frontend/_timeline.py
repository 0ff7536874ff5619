"""The review's timeline: where each element and robot is at a point of a plan (pure logic).

A point of the timeline is ``(k, u)``: ``k`` steps are done and the fraction ``u`` ∈ [0, 1] of
step ``k``'s motion has played. The robots follow each step's sampled trajectories, linearly
interpolated between the samples (a plan without paths has only its switching configurations,
one with P_full/RRT paths has many samples; both read the same). An agent without a trajectory
in a step keeps its configuration from the step before (or its home).

The element of step ``k`` rides with whoever holds it (:class:`planner.plan.Holding`): before
the first hold it waits at the pick pose (the stock), during a handover the agent that took it
first keeps it until its hold ends (both grippers meet there), after the last hold it is in its
target pose. Steps without holds show their element only once the step is done.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.geometry import pose_to_matrix
from planner.plan import PlanStep

Array = NDArray[np.float64]

#: ``tool_pose(agent, q)`` → (4, 4) world pose of the agent's tool at ``q`` (n_dof,).
ToolPose = Callable[[str, Array], Array]


def interpolate(t: Array, q: Array, at: float) -> Array:
    """Configuration at time ``at`` of samples ``q`` (n, n_dof) at times ``t`` (n,), clamped.

    Linear between neighbouring samples; before the first sample the first, after the last the
    last.
    """
    if len(t) == 1 or at <= t[0]:
        return q[0].copy()
    if at >= t[-1]:
        return q[-1].copy()
    i = int(np.searchsorted(t, at, side="right"))
    t0, t1 = t[i - 1], t[i]
    w = 0.0 if t1 <= t0 else (at - t0) / (t1 - t0)
    return (1.0 - w) * q[i - 1] + w * q[i]


@dataclass(frozen=True, eq=False)
class AgentPath:
    """One agent's sampled motion over a step: ``t`` (n,) seconds, ``q`` (n, n_dof)."""

    t: Array
    q: Array

    def at(self, t: float) -> Array:
        """(n_dof,) configuration at ``t`` seconds from the start of the step."""
        return interpolate(self.t, self.q, t)


@dataclass(frozen=True, eq=False)
class Hold:
    """An agent holding the step's element from ``t_start`` to ``t_end`` with a grasp.

    ``T_tool_element`` (4, 4) is the element's frame in the agent's tool frame.
    """

    agent: str
    t_start: float
    t_end: float
    T_tool_element: Array


@dataclass(frozen=True, eq=False)
class StepMotion:
    """What moves during one plan step."""

    order: int
    element: str
    duration: float
    paths: Mapping[str, AgentPath]
    holds: tuple[Hold, ...]

    @classmethod
    def of(cls, step: PlanStep) -> StepMotion:
        """The motion of a plan step (trajectories with fewer than one sample are skipped)."""
        paths = {}
        for tr in step.trajectories:
            if not tr.t or not tr.q:
                continue
            t = np.asarray(tr.t, dtype=float)
            q = np.atleast_2d(np.asarray(tr.q, dtype=float))
            n = min(len(t), len(q))
            paths[tr.agent] = AgentPath(t[:n], q[:n])
        holds = tuple(
            sorted(
                (
                    Hold(
                        h.agent,
                        h.t_start,
                        h.t_end,
                        pose_to_matrix(h.grasp_position, h.grasp_quaternion_wxyz),
                    )
                    for h in step.holding
                ),
                key=lambda h: (h.t_start, h.t_end),
            )
        )
        ends = [p.t[-1] for p in paths.values()] + [h.t_end for h in holds]
        duration = max([step.duration, *ends]) if ends else step.duration
        return cls(step.order, step.element, float(duration), paths, holds)

    def holder_at(self, t: float) -> tuple[Hold, float] | None:
        """The hold that carries the element at ``t`` and the time to evaluate its agent at.

        Before the first hold: the first hold at its start (the element waits at the pick
        pose). Between holds: the one that started first among those covering ``t``, or the
        last one that ended, at its end. After the last hold: None (the element is placed).
        """
        if not self.holds:
            return None
        if t < self.holds[0].t_start:
            return self.holds[0], self.holds[0].t_start
        covering = [h for h in self.holds if h.t_start <= t <= h.t_end]
        if covering:
            return covering[0], t
        if t > max(h.t_end for h in self.holds):
            return None
        ended = max((h for h in self.holds if h.t_end < t), key=lambda h: h.t_end)
        return ended, ended.t_end


@dataclass(frozen=True)
class Moving:
    """The element in motion at a point of the timeline and its world pose (4, 4)."""

    element: str
    agent: str | None
    T_world_element: Array


@dataclass(frozen=True)
class Frame:
    """Everything the scene shows at one point of the timeline.

    Attributes:
        k: steps done (0 … n).
        u: fraction of step ``k`` played (0 when ``k == n``).
        placed: elements in their target pose.
        moving: the element of step ``k`` while it is carried (None otherwise).
        configurations: (n_dof,) configuration of every agent, by name.
        step: index of the step the frame is in (``k``), or the last step when all are done.
    """

    k: int
    u: float
    placed: frozenset[str]
    moving: Moving | None
    configurations: Mapping[str, Array]
    step: int | None


class Timeline:
    """The steps of one plan in order, from the robots' home configurations.

    ``extend`` appends steps as a running job stores them (live review); ``truncate`` drops
    those a run that went back undid.
    """

    def __init__(self, home: Mapping[str, Array], steps: Iterable[PlanStep] = ()) -> None:
        self.home = {a: np.asarray(q, dtype=float) for a, q in home.items()}
        self.motions: list[StepMotion] = []
        self._ends: list[dict[str, Array]] = [dict(self.home)]
        self.extend(steps)

    @property
    def n(self) -> int:
        """Number of steps."""
        return len(self.motions)

    def extend(self, steps: Iterable[PlanStep]) -> int:
        """Append steps (those already present, by order, are skipped); returns how many."""
        added = 0
        for step in sorted(steps, key=lambda s: s.order):
            if step.order < self.n:
                continue
            motion = StepMotion.of(step)
            end = dict(self._ends[-1])
            for agent, path in motion.paths.items():
                end[agent] = path.q[-1].copy()
            self.motions.append(motion)
            self._ends.append(end)
            added += 1
        return added

    def truncate(self, n: int) -> None:
        """Keep the first ``n`` steps (the run went back and undid the others)."""
        del self.motions[max(0, n) :]
        del self._ends[max(0, n) + 1 :]

    def order_of(self) -> dict[str, int]:
        """Step index of every planned element."""
        return {m.element: i for i, m in enumerate(self.motions)}

    def elements(self, k: int) -> list[str]:
        """Elements of the first ``k`` steps."""
        return [m.element for m in self.motions[: max(0, k)]]

    def clamp(self, k: int, u: float) -> tuple[int, float]:
        """The point ``(k, u)`` inside the timeline (``u`` is 0 at the end)."""
        k = int(min(max(k, 0), self.n))
        u = 0.0 if k == self.n else float(min(max(u, 0.0), 1.0))
        return k, u

    def configurations(self, k: int, u: float) -> dict[str, Array]:
        """(n_dof,) configuration of every agent at ``(k, u)``."""
        k, u = self.clamp(k, u)
        out = dict(self._ends[k])
        if k < self.n:
            motion = self.motions[k]
            t = u * motion.duration
            for agent, path in motion.paths.items():
                out[agent] = path.at(t)
        return out

    def frame(self, k: int, u: float, tool_pose: ToolPose) -> Frame:
        """The frame at ``(k, u)``."""
        k, u = self.clamp(k, u)
        configurations = self.configurations(k, u)
        placed = set(self.elements(k))
        moving = None
        if k < self.n:
            motion = self.motions[k]
            t = u * motion.duration
            holder = motion.holder_at(t)
            if holder is not None:
                hold, at = holder
                path = motion.paths.get(hold.agent)
                q = path.at(at) if path is not None else configurations.get(hold.agent)
                if q is not None:
                    T = tool_pose(hold.agent, q) @ hold.T_tool_element
                    moving = Moving(motion.element, hold.agent, T)
            elif motion.holds or u >= 1.0:
                placed.add(motion.element)
        step = k if k < self.n else (self.n - 1 if self.n else None)
        return Frame(k, u, frozenset(placed), moving, configurations, step)


def shared_length(timelines: Sequence[Timeline]) -> int:
    """Steps of a shared timeline: the longest plan's."""
    return max((t.n for t in timelines), default=0)


def step_seconds(timelines: Sequence[Timeline], k: int) -> float:
    """Duration of step ``k`` on a shared timeline: the longest of the plans' (at least 1 s)."""
    durations = [t.motions[k].duration for t in timelines if k < t.n]
    return max([1.0, *durations])
