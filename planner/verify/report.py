"""What the verifier is told (:class:`VerifyConfig`) and what it answers (:class:`Violation`,
:class:`VerifyReport`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

ViolationKind = Literal[
    "collision",
    "grasp",
    "joint_limit",
    "velocity",
    "acceleration",
    "handover",
    "target",
    "continuity",
    "stability",
    "export",
    "plan",
]


@dataclass(frozen=True)
class VerifyConfig:
    """Tolerances of the replay (metres, radians, seconds).

    The replay's own, not a branch of :class:`planner.config.PlannerConfig`: it is a second
    opinion on a plan, so it shares none of the planner's settings — a tolerance loosened for
    the bounds must not loosen the check of what they produced."""

    max_step: float = 0.01
    """No point of a robot shape or carried element moves more than this (m) between two
    checked states."""

    robot_tolerance: float = 3e-3
    """A robot shape may overlap anything by this much (m): touching is not colliding."""

    grasp_tolerance: float = 2e-3
    """A tool shape may touch an element, the one it holds included, and sink into it no
    deeper than this (m)."""

    element_tolerance: float = 5e-3
    """An element may overlap another element, the ground or a keep-out zone by this much (m)
    beyond the overlap the two have at their targets (which the design accepts)."""

    touch_tolerance: float = 3e-3
    """A tool takes and lets go of an element by touch: its tool point is this close (m) to
    the element's surface then."""

    handover_tolerance: float = 1e-3
    """Both holders of a handover agree on the element's pose within this (m, rad)."""

    target_tolerance: float = 1e-3
    """An element ends this close (m, rad) to its target pose."""

    limit_tolerance: float = 1e-6
    """Joint values may exceed their limits by this (m or rad)."""

    rate_tolerance: float = 1e-6
    """Velocities and accelerations may exceed their declared limits by this share."""

    continuity_tolerance: float = 1e-6
    """A step starts this close (per joint) to where the previous one ended."""

    export_tolerance: float = 1e-3
    """A glTF node's element is this close (m, at its box's corners) to the plan's."""

    friction: float | None = None
    """Friction coefficient of the equilibrium check; None: the design's own."""


@dataclass(frozen=True)
class Violation:
    """One thing wrong with a plan.

    Attributes:
        kind: ``collision``, ``grasp``, ``joint_limit``, ``velocity``, ``acceleration``,
            ``handover``, ``target``, ``continuity``, ``stability``, ``export`` or ``plan``
            (the plan is malformed).
        step: index of the step in ``Plan.steps``.
        element: the step's element.
        time: seconds from the start of the step (of the worst state of a run).
        bodies: the bodies involved: ``crane/hook`` (robot shape), ``held:ID`` (the step's
            element while held), ``stock:ID`` (waiting at the stock), ``element:ID``
            (placed), ``keep-out:NAME``, ``@ground``, or a joint ``crane.z``.
        depth: penetration depth (m) of a collision, else the size of the error (m, rad,
            m/s, m/s² or their angular units).
        detail: the violation in words.
        t_end: end of the run of consecutive states with this violation (= ``time`` for one).
    """

    kind: ViolationKind
    step: int
    element: str
    time: float
    bodies: tuple[str, ...]
    depth: float
    detail: str
    t_end: float


@dataclass(frozen=True)
class VerifyReport:
    """The outcome of a replay.

    Attributes:
        ok: no violation.
        violations: every violation, by step and time.
        steps: steps replayed.
        states: states checked for collisions.
        max_step: the replay's spacing (m).
        wall_time: seconds.
        notes: what the replay could not check, in words (limits the robot file does not
            declare, an export not given).
        exact_checks: exact (coal) queries made after the broad phase.
    """

    ok: bool
    violations: tuple[Violation, ...]
    steps: int
    states: int
    max_step: float
    wall_time: float
    notes: tuple[str, ...] = ()
    exact_checks: int = 0

    def summary(self) -> str:
        """One line per violation (or ``ok``), then the notes."""
        if self.ok:
            lines = [f"ok: {self.steps} steps, {self.states} states checked"]
        else:
            lines = [
                f"step {v.step} ({v.element}) t={v.time:.3f}s {v.kind}: {v.detail}"
                for v in self.violations
            ]
        return "\n".join(lines + [f"note: {n}" for n in self.notes])
