"""Skeletons: the action sequence of a subgoal and the modes it induces (paper eq. (3), Table II).

For each of the n_h elements of a subgoal the skeleton is ``pick`` (the crane touches the
element at the stock area and holds it, ``stable``), ``liftUp`` (``postLift``), ``handover``
(the mobile robot touches it above its target, ``preHandover``, and takes it over) and
``place`` (``fitPose`` at the target; the mobile robot lets go). Action k switches at time
kT; the mode of phase k+1 says who holds what (Table I ``stable``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

ActionName = Literal["pick", "liftUp", "handover", "place"]

#: The actions of one element, in order (eq. (3)).
ELEMENT_ACTIONS: tuple[ActionName, ...] = ("pick", "liftUp", "handover", "place")


@dataclass(frozen=True)
class Action:
    """One symbolic action a_k.

    Attributes:
        name: ``pick``, ``liftUp``, ``handover`` or ``place``.
        element: id of the element it acts on.
        index: position of that element in the skeleton (0-based).
    """

    name: ActionName
    element: str
    index: int


@dataclass(frozen=True)
class Skeleton:
    """The action sequence a_1 … a_K of one subgoal (K = 4 n_h).

    Attributes:
        elements: the elements placed, in order.
    """

    elements: tuple[str, ...]

    @property
    def actions(self) -> tuple[Action, ...]:
        """a_1 … a_K: pick, liftUp, handover, place per element."""
        return tuple(
            Action(name, eid, i) for i, eid in enumerate(self.elements) for name in ELEMENT_ACTIONS
        )

    @property
    def n_switches(self) -> int:
        """K, the number of actions (switching times T, 2T, …, KT)."""
        return 4 * len(self.elements)

    def switch(self, index: int, action: ActionName) -> int:
        """Switch number k (1-based, time kT) of an element's action."""
        return 4 * index + ELEMENT_ACTIONS.index(action) + 1

    def mode_after(self, index: int, k: int) -> Literal["stock", "crane", "mobile", "target"]:
        """Where element ``index`` is during the phase that follows switch k (k = 0: start)."""
        pick, handover, place = (self.switch(index, a) for a in ("pick", "handover", "place"))
        if k < pick:
            return "stock"
        if k < handover:
            return "crane"
        if k < place:
            return "mobile"
        return "target"

    def holder(self, index: int, k: int) -> Literal["stock", "crane", "mobile", "target"]:
        """Where element ``index`` is at switch k (after that switch's action took effect).

        At the handover switch itself both agents touch it; this returns ``crane`` there, the
        agent whose grasp defines its pose at that instant. At the place switch it returns
        ``mobile``: the mobile robot still touches it, and fitPose holds it at its target.
        """
        pick, handover, place = (self.switch(index, a) for a in ("pick", "handover", "place"))
        if k < pick:
            return "stock"
        if k <= handover:
            return "crane"
        if k <= place:
            return "mobile"
        return "target"
