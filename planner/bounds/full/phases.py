"""The K phases of a skeleton: the motions between consecutive switching configurations.

Owns :class:`Phase`, :func:`phases_of` and :data:`MOVING`. A phase k is the path of eq. (4)
(paper §IV-D) from x^seq_{k-1} to x^seq_k, both fixed by P_seq; its mode (Tables I–II) says
who holds the element, with which grasp, and what is placed; the agents that move follow the
robots' roles (§V-B).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from planner.bounds.base import BoundResult
from planner.logic import ELEMENT_ACTIONS, ActionName
from planner.problem import BoundProblem
from planner.robots.fleet import Fleet

Array = NDArray[np.float64]

#: The agents that move in the phase ending with each action (the others wait, §V-B roles).
MOVING: dict[ActionName, tuple[str, ...]] = {
    "pick": ("crane",),
    "liftUp": ("crane",),
    "handover": ("crane", "mobile"),
    "place": ("mobile",),
}


@dataclass(frozen=True)
class Phase:
    """One phase of a skeleton: the motion that ends with action a_k (paper eq. (4)).

    Attributes:
        k: switch number (1-based) at its end.
        action: the action at its end.
        element: id of that action's element.
        q0, q1: agent → (n_dof,) switching configurations at its start and end (x^seq).
        moving: the agents that move (the others wait at ``q0``).
        holder: the agent that holds ``element`` during the phase, or None (it waits at
            the stock).
        grasp: (4, 4) T_tool_element of the holder's grasp, or None.
        T_static: (4, 4) the element's pose while nobody holds it (at the stock), or None.
        placed: elements at their targets during the phase (obstacles).
        contacts: (agent, element, end) for each tool that touches ``element`` at the phase's
            ``start`` or ``end`` (it takes it there, or has just let go of it).
    """

    k: int
    action: ActionName
    element: str
    q0: Mapping[str, Array]
    q1: Mapping[str, Array]
    moving: tuple[str, ...]
    holder: str | None
    grasp: Array | None
    T_static: Array | None
    placed: frozenset[str]
    contacts: tuple[tuple[str, str, Literal["start", "end"]], ...]

    @property
    def label(self) -> str:
        """``"handover e12"``."""
        return f"{self.action} {self.element}"

    def element_pose(self, q: Mapping[str, Array], fleet: Fleet) -> Array:
        """(4, 4) the element's world pose at configuration ``q``."""
        if self.holder is None:
            assert self.T_static is not None
            return self.T_static
        assert self.grasp is not None
        return fleet.robot(self.holder).tool_pose(q[self.holder]) @ self.grasp


def phases_of(problem: BoundProblem, seq: BoundResult) -> tuple[Phase, ...]:
    """The K phases of a subgoal from its P_seq solution (configurations, poses, grasps)."""
    if seq.configurations is None:
        raise ValueError("P_seq has no solution to take the switching configurations from")
    fleet = problem.fleet
    crane, mobile = fleet.crane.name, fleet.mobile.name
    roles = {"crane": crane, "mobile": mobile}
    Q = seq.configurations
    out = []
    elements = problem.skeleton.elements
    for k in range(1, problem.skeleton.n_switches + 1):
        j, action = (k - 1) // 4, ELEMENT_ACTIONS[(k - 1) % 4]
        eid = elements[j]
        q0 = {a: np.asarray(Q[a][k - 1], dtype=float) for a in (crane, mobile)}
        q1 = {a: np.asarray(Q[a][k], dtype=float) for a in (crane, mobile)}
        grasps = seq.grasps.get(eid, {})
        holder = {"pick": None, "liftUp": crane, "handover": crane, "place": mobile}[action]
        T_static = None
        if holder is None:
            # Waiting at the stock: where the crane's grasp at the pick says it is.
            T_static = fleet.crane.tool_pose(q1[crane]) @ grasps[crane]
        contacts: list[tuple[str, str, Literal["start", "end"]]] = []
        if action == "pick":
            contacts.append((crane, eid, "end"))
        elif action == "handover":
            contacts.append((mobile, eid, "end"))
        elif action == "place":
            contacts.append((crane, eid, "start"))
        placed = problem.placed | frozenset(elements[:j])
        out.append(
            Phase(
                k,
                action,
                eid,
                q0,
                q1,
                tuple(roles[r] for r in MOVING[action]),
                holder,
                None if holder is None else np.asarray(grasps[holder], dtype=float),
                T_static,
                placed,
                tuple(contacts),
            )
        )
    return tuple(out)
