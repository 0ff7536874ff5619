"""The symbolic domain of the construction task (paper §III-A, §V-D.1, Tables I–II).

Two agents with mixed capabilities: a *lifter* (the crane) picks an element from the stock
area, lifts it, and hands it over above its target to a *placer* (the mobile robot), which
places it from above. Actions and the path constraints they imply (Table II; brackets mark
a predicate that holds only at the switch):

==========================  ==============================================================
``(pick crane X)``          [touch crane X] (stable crane X)
``(liftUp X crane)``        (postLift X stock)
``(handover mobile X T)``   [touch mobile X] (stable mobile X) (preHandover X mobile T)
``(place X T)``             [stable T X] (fitPose X T)
==========================  ==============================================================

Elements are delivered to the stock area one at a time, so the crane picks the next element
only once it has handed the last one over; the two agents may then work in parallel (the
crane fetches the next element while the mobile robot places the last). An element can be
picked only when it is *placeable*: it stands on the ground (or is a support), or it touches
an element that is placed, or will be placed earlier in the same sequence.

The subgoal of eq. (3) is reached when at least ``n_h`` more elements are placed; the
:class:`Skeleton` of a subgoal is its action sequence, and the bounds' NLPs are built over it
(:mod:`planner.nlp.construction`). The actions, their names and the skeleton are defined here
only.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterator, Mapping
from dataclasses import dataclass, field, replace
from typing import Literal

from planner.design import Design

#: The operators of the domain (Table II).
ActionName = Literal["pick", "liftUp", "handover", "place"]

#: The actions of one element, in order (eq. (3)): the crane picks and lifts it, the mobile
#: robot takes it over and places it.
ELEMENT_ACTIONS: tuple[ActionName, ...] = ("pick", "liftUp", "handover", "place")

#: Where an element is in a skeleton's phases: in stock, held by one of the two agents, or at
#: its target (Table I ``stable``).
Where = Literal["stock", "crane", "mobile", "target"]

#: Where an element is on its way: in stock, held by the crane, lifted, held by the mobile
#: robot, placed. The stage also fixes which agent holds it.
Stage = Literal["crane", "lifted", "mobile"]


@dataclass(frozen=True)
class Agents:
    """The names of the two agents in the fleet file."""

    lifter: str = "crane"
    placer: str = "mobile"

    def acting(self, action: ActionName) -> str:
        """The agent that performs an action: the lifter picks and lifts, the placer takes the
        element over and places it."""
        return self.lifter if action in ("pick", "liftUp") else self.placer


@dataclass(frozen=True)
class Action:
    """A grounded action a_k: its operator, the acting agent and the element.

    Attributes:
        name: ``pick``, ``liftUp``, ``handover`` or ``place``.
        agent: the agent that acts (:meth:`Agents.acting`).
        element: id of the element it acts on.
    """

    name: ActionName
    agent: str
    element: str

    def __str__(self) -> str:
        return f"({self.name} {self.agent} {self.element})"


@dataclass(frozen=True)
class SymbolicState:
    """A state of the symbolic domain.

    Attributes:
        placed: elements at their targets (fitPose holds, fixed to the world).
        in_hand: the element on its way, with its stage, per element (at most one with the
            crane — stage ``crane`` or ``lifted`` — and one with the mobile robot).
    """

    placed: frozenset[str] = frozenset()
    in_hand: tuple[tuple[str, Stage], ...] = ()

    def stage(self, element: str) -> Stage | None:
        """The element's stage when it is on its way, else None."""
        for e, s in self.in_hand:
            if e == element:
                return s
        return None

    def held_by_lifter(self) -> str | None:
        """The element the crane holds, if any."""
        return next((e for e, s in self.in_hand if s in ("crane", "lifted")), None)

    def held_by_placer(self) -> str | None:
        """The element the mobile robot holds, if any."""
        return next((e for e, s in self.in_hand if s == "mobile"), None)

    def _with(self, element: str, stage: Stage | None) -> SymbolicState:
        rest = tuple((e, s) for e, s in self.in_hand if e != element)
        in_hand = tuple(sorted((*rest, (element, stage)))) if stage else rest
        return replace(self, in_hand=in_hand)


@dataclass(frozen=True)
class Domain:
    """The grounded domain for one design: elements, who touches whom, who stands alone.

    Attributes:
        elements: all element ids.
        neighbors: contact-graph neighbours of each element.
        grounded: elements that stand without others (supports, on the ground).
        agents: the two agents' names.
        priority: orders the ``pick`` candidates (lower first) given the elements placed or
            about to be; the breadth-first expansion then meets the promising orders first.
        last: picked after every other candidate, whatever their priority (see
            :meth:`demoting`).
    """

    elements: tuple[str, ...]
    neighbors: Mapping[str, tuple[str, ...]]
    grounded: frozenset[str]
    agents: Agents = field(default_factory=Agents)
    priority: Callable[[str, frozenset[str]], float] | None = None
    last: frozenset[str] = frozenset()

    def demoting(self, elements: Collection[str]) -> Domain:
        """This domain with ``elements`` picked after all others: the expansion's first
        skeletons then place none of them while another element can go in their place.

        The expansion yields at most ``max_skeletons`` orders, lexicographically first; with the
        priority alone, the best-ranked part is in nearly all of them at n_h ≥ 2 (first, or
        second after each of the others). When that part cannot be placed (no pose is left for
        it), every order of the subgoal fails on it and the subgoal fails as a whole; demoted,
        it leaves room for the orders without it."""
        return replace(self, last=frozenset(elements))

    def placeable(self, element: str, placed: frozenset[str]) -> bool:
        """Can the element be placed given the placed set (ground or a placed neighbour)?"""
        if element in placed:
            return False
        return element in self.grounded or any(n in placed for n in self.neighbors[element])

    def placeable_set(self, placed: frozenset[str]) -> list[str]:
        """All elements placeable next, in the design's order."""
        return [e for e in self.elements if self.placeable(e, placed)]

    def applicable(self, state: SymbolicState) -> list[Action]:
        """The actions A(s) applicable in a state, in a fixed order."""
        a = self.agents
        out: list[Action] = []
        placer = state.held_by_placer()
        if placer is not None:
            out.append(Action("place", a.placer, placer))
        lifter = state.held_by_lifter()
        if lifter is not None:
            if state.stage(lifter) == "crane":
                out.append(Action("liftUp", a.lifter, lifter))
            elif placer is None:
                out.append(Action("handover", a.placer, lifter))
        else:
            # "Will be placed before it" counts: the element held by the mobile robot.
            soon = state.placed | ({placer} if placer else frozenset())
            picks = [e for e in self.elements if e not in soon and self.placeable(e, soon)]
            if self.priority is not None:
                key = self.priority
                picks.sort(key=lambda e: key(e, soon))
            if self.last:
                picks.sort(key=lambda e: e in self.last)  # stable: the priority's order kept
            out += [Action("pick", a.lifter, e) for e in picks]
        return out

    def succ(self, state: SymbolicState, action: Action) -> SymbolicState:
        """succ(s, a): the state after an applicable action (ValueError when not applicable)."""
        if action not in self.applicable(state):
            raise ValueError(f"{action} is not applicable in {state}")
        e = action.element
        if action.name == "pick":
            return state._with(e, "crane")
        if action.name == "liftUp":
            return state._with(e, "lifted")
        if action.name == "handover":
            return state._with(e, "mobile")
        return replace(state._with(e, None), placed=state.placed | {e})

    def after(self, state: SymbolicState, skeleton: Skeleton) -> SymbolicState:
        """The state after a skeleton's actions from ``state`` (ValueError when one of them is
        not applicable)."""
        for action in skeleton.actions:
            state = self.succ(state, action)
        return state


@dataclass(frozen=True)
class Skeleton:
    """The action sequence a_1 … a_K of one subgoal (eq. (3), K = 4 n_h) and the modes it
    induces.

    For each element in turn: ``pick`` (the crane touches the element at the stock area and
    holds it, ``stable``), ``liftUp`` (``postLift``), ``handover`` (the mobile robot touches it
    above its target, ``preHandover``, and takes it over) and ``place`` (``fitPose`` at the
    target; the mobile robot lets go). Action k switches at time kT; the mode of phase k + 1
    says who holds what (Table I ``stable``). The logic tree's expansion (:func:`expand`) finds
    skeletons; the bounds' NLPs (:mod:`planner.nlp.construction`) are built over them.

    Attributes:
        elements: the elements placed, in order.
        agents: the agents that act (see :meth:`Agents.acting`).
    """

    elements: tuple[str, ...]
    agents: Agents = field(default_factory=Agents)

    @property
    def actions(self) -> tuple[Action, ...]:
        """a_1 … a_K: pick, liftUp, handover, place per element, one element after the other."""
        return tuple(
            Action(name, self.agents.acting(name), eid)
            for eid in self.elements
            for name in ELEMENT_ACTIONS
        )

    @property
    def n_switches(self) -> int:
        """K, the number of actions (switching times T, 2T, …, KT)."""
        return len(ELEMENT_ACTIONS) * len(self.elements)

    def switch(self, index: int, action: ActionName) -> int:
        """Switch number k (1-based, time kT) of the action of element ``index`` (0-based)."""
        return len(ELEMENT_ACTIONS) * index + ELEMENT_ACTIONS.index(action) + 1

    def mode_after(self, index: int, k: int) -> Where:
        """Where element ``index`` is during the phase that follows switch k (k = 0: start)."""
        pick, handover, place = (self.switch(index, a) for a in ("pick", "handover", "place"))
        if k < pick:
            return "stock"
        if k < handover:
            return "crane"
        if k < place:
            return "mobile"
        return "target"

    def holder(self, index: int, k: int) -> Where:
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


def subgoal_reached(start: SymbolicState, state: SymbolicState, n_h: int) -> bool:
    """Eq. (3): at least n_h more elements placed than at the start (with nothing in hand)."""
    return len(state.placed - start.placed) >= n_h and not state.in_hand


def expand(
    domain: Domain,
    start: SymbolicState,
    n_h: int,
    *,
    max_skeletons: int = 20,
    max_nodes: int = 100_000,
) -> Iterator[Skeleton]:
    """The logic tree's skeletons reaching the subgoal (§IV-F), in breadth-first order.

    Yields at most one skeleton per placement order (the first, shortest interleaving found),
    at most ``max_skeletons`` of them, expanding at most ``max_nodes`` tree nodes. The first
    interleaving of an order is the one that places each element before picking the next
    (``place`` comes first among the applicable actions): the :class:`Skeleton` of the order.

    Every skeleton of a subgoal has the same length (four actions per element), so the
    breadth-first order of the complete ones is the lexicographic order of their actions
    (each state's actions in ``Domain.applicable``'s order). The walk is depth-first in that
    order, which meets them in the same sequence without first visiting every shorter
    sequence: breadth first, the partial sequences of a wide front of candidate picks (tens of
    them, each with its interleavings) use up the node budget before a third placement when
    n_h = 3.
    """
    n_h = min(n_h, len(set(domain.elements) - start.placed))
    stack: list[tuple[SymbolicState, tuple[Action, ...]]] = [(start, ())]
    seen_orders: set[tuple[str, ...]] = set()
    visited: set[tuple[SymbolicState, tuple[str, ...]]] = set()
    nodes = 0
    while stack and nodes < max_nodes and len(seen_orders) < max_skeletons:
        state, actions = stack.pop()
        order = tuple(a.element for a in actions if a.name == "place")
        # Marked when expanded, not when met: the lexicographically first path to a
        # (state, order) is the one expanded.
        if (state, order) in visited:
            continue
        visited.add((state, order))
        nodes += 1
        if subgoal_reached(start, state, n_h):
            if order not in seen_orders:
                seen_orders.add(order)
                skeleton = Skeleton(order, domain.agents)
                assert skeleton.actions == actions, "the first interleaving is sequential"
                yield skeleton
            continue
        committed = len(state.placed - start.placed) + len(state.in_hand)
        children = []
        for action in domain.applicable(state):
            if action.name == "pick" and committed >= n_h:
                continue  # the subgoal's elements are all on their way
            nxt = domain.succ(state, action)
            child = order + ((action.element,) if action.name == "place" else ())
            if (nxt, child) not in visited:
                children.append((nxt, (*actions, action)))
        stack.extend(reversed(children))


def domain_of(
    design: Design,
    agents: Agents | None = None,
    priority: Callable[[str, frozenset[str]], float] | None = None,
) -> Domain:
    """The domain of a design: its elements, contact graph and grounded elements."""
    return Domain(
        elements=tuple(e.id for e in design.elements),
        neighbors=design.neighbors,
        grounded=frozenset(design.supports),
        agents=agents or Agents(),
        priority=priority,
    )
