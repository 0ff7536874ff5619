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

The subgoal of eq. (3) is reached when at least ``n_h`` more elements are placed.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterator, Mapping
from dataclasses import dataclass, field, replace
from typing import Literal

from planner.design import Design

ActionName = Literal["pick", "liftUp", "handover", "place"]

#: Where an element is on its way: in stock, held by the crane, lifted, held by the mobile
#: robot, placed. The stage also fixes which agent holds it.
Stage = Literal["crane", "lifted", "mobile"]


@dataclass(frozen=True)
class Agents:
    """The names of the two agents in the fleet file."""

    lifter: str = "crane"
    placer: str = "mobile"


@dataclass(frozen=True)
class Action:
    """A grounded action: its operator, the acting agent and the element."""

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

        The expansion yields at most 20 orders, lexicographically first; with the priority
        alone, the best-ranked part is in nearly all of them at n_h ≥ 2 (first, or second after
        each of the others). On the pavilion (ψ_neighbors, n_max = 2, with paths), seg-264, with
        no pose left after step 255, was in every order tried by 57 subgoals with n_h = 2, and
        each of them failed on it: 18 of the run's 62 minutes."""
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


@dataclass(frozen=True)
class Skeleton:
    """An action sequence a_{1:K} that reaches a subgoal, and the elements it places in order."""

    actions: tuple[Action, ...]
    order: tuple[str, ...]
    final: SymbolicState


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
    at most ``max_skeletons`` of them, expanding at most ``max_nodes`` tree nodes.

    Every skeleton of a subgoal has the same length (four actions per element), so the
    breadth-first order of the complete ones is the lexicographic order of their actions
    (each state's actions in ``Domain.applicable``'s order). The walk is depth-first in that
    order, which meets them in the same sequence without first visiting every shorter
    sequence: breadth first, n_h = 3 on the pavilion spent its whole budget of 20 000 nodes on
    the partial sequences of 40 candidate picks and never reached a third placement.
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
                yield Skeleton(actions, order, state)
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
