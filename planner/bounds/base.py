"""The shared interface of the bounds of hierarchy (5): P_stab ≺ P_pose ≺ P_seq ≺ P_RRT ≺ P_full.

Every bound is a pure function ``(problem, config, deadline) -> BoundResult`` (§IV-F): it
returns a status with its reason and the data that shows it, and never raises for a planning
failure. ``INFEASIBLE`` means the bound's own budget (t_max, §IV-E) ran out or a necessary
condition failed; ``TIMEOUT`` means the caller's deadline or cancel token stopped it first.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from planner.scene import Collision

Array = NDArray[np.float64]


class BoundStatus(Enum):
    """The answer of a bound."""

    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    TIMEOUT = "timeout"


@dataclass(frozen=True)
class BoundFailure:
    """The data that shows why a bound failed (what a review page draws); the plan records
    the part it leaves unplaced as a :class:`planner.plan.Failure`.

    Attributes:
        element: id of the element the failure is about, or None.
        action: the action at which it failed (``pick``, ``handover``, …), or None.
        waypoint: the waypoint (1-based switch number) at which it failed, or None.
        configuration: agent → (n_dof,) the configuration that failed there, or None.
        collisions: what collided there (coal's exact check).
        limit_violations: joints outside their limits there.
        nlp_status: IPOPT's return status of the last solve ('' when none ran).
        violation: largest constraint violation of the last solve (NaN when none ran).
        constraint: name of the constraint rows with that violation.
    """

    element: str | None = None
    action: str | None = None
    waypoint: int | None = None
    configuration: Mapping[str, Array] | None = None
    collisions: tuple[Collision, ...] = ()
    limit_violations: tuple[str, ...] = ()
    nlp_status: str = ""
    violation: float = float("nan")
    constraint: str = ""


@dataclass(frozen=True)
class BoundResult:
    """The answer of one bound.

    Attributes:
        bound: ``pose``, ``seq``, … (which bound answered).
        status: feasible, infeasible or timeout.
        reason: the answer in words, naming the element(s); empty when feasible.
        configurations: agent → (n_waypoints + 1, n_dof) joint values at the start and at
            each waypoint of the bound (P_pose: the final one; P_seq: each switch), or None.
        waypoints: label of each waypoint (``"pick 12"``, …), in order.
        element_poses: element id → (n_waypoints, 4, 4) poses while it is an object of the
            NLP (NaN elsewhere).
        grasps: element id → agent → (4, 4) T_tool_element of each grasp (Table I stable).
        cost: the objective (f_path) of the solution, NaN when there is none.
        restarts: attempts after the first (§IV-E).
        attempts: NLP attempts made.
        iterations: IPOPT iterations over all attempts.
        wall_time: seconds on the wall clock.
        cpu_time: seconds of this process's CPU.
        failure: the data of the last failure, None when feasible.
        slung: elements the crane hangs from its sling (``planner.nlp.grasp``), not by touch.
    """

    bound: str
    status: BoundStatus
    reason: str = ""
    configurations: Mapping[str, Array] | None = None
    waypoints: tuple[str, ...] = ()
    element_poses: Mapping[str, Array] = field(default_factory=dict)
    grasps: Mapping[str, Mapping[str, Array]] = field(default_factory=dict)
    cost: float = float("nan")
    restarts: int = 0
    attempts: int = 0
    iterations: int = 0
    wall_time: float = 0.0
    cpu_time: float = 0.0
    failure: BoundFailure | None = None
    slung: frozenset[str] = frozenset()

    @property
    def feasible(self) -> bool:
        """The bound found a solution."""
        return self.status is BoundStatus.FEASIBLE

    def final_configuration(self) -> dict[str, Array] | None:
        """agent → (n_dof,) the configuration at the last waypoint (the next subgoal's start)."""
        if self.configurations is None:
            return None
        return {name: q[-1].copy() for name, q in self.configurations.items()}
