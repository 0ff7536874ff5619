"""The input of a bound: what stands, what is placed next, by whom, from where (§III–IV).

A :class:`BoundProblem` is a value: the design, the set of placed elements, the skeleton of
the subgoal (eq. (3)), the fleet and the collision world, and the configuration the agents
start from (the previous subgoal's end). The workspace it carries is a cache of compiled NLPs
shared by the problems of one run; it changes no answer.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from planner.design import Design
from planner.logic import Skeleton
from planner.nlp.workspace import Workspace
from planner.robots.fleet import Fleet, load_fleet
from planner.scene import Scene

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class BoundProblem:
    """One subgoal for the bounds.

    Attributes:
        design: the design.
        placed: ids of the elements standing before the subgoal.
        skeleton: the elements to place and their actions (pick, liftUp, handover, place).
        fleet: the agents.
        scene: the collision world (synchronised to ``placed`` by each bound).
        start: agent → (n_dof,) configuration at the start of the subgoal.
        place_hint: agent → (n_dof,) a configuration that places the last element (a P_pose
            solution), used by P_seq's warm start; None to derive one.
        workspace: compiled NLPs and caches of this design and fleet.
    """

    design: Design
    placed: frozenset[str]
    skeleton: Skeleton
    fleet: Fleet
    scene: Scene
    start: Mapping[str, Array]
    place_hint: Mapping[str, Array] | None = None
    workspace: Workspace = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.workspace is None:
            object.__setattr__(self, "workspace", Workspace(self.design, self.fleet, self.scene))
        ws = self.workspace
        if ws.design is not self.design or ws.fleet is not self.fleet or ws.scene is not self.scene:
            raise ValueError("the workspace belongs to another design, fleet or scene")
        known = {e.id for e in self.design.elements}
        for eid in (*self.skeleton.elements, *self.placed):
            if eid not in known:
                raise KeyError(f"element {eid!r} is not in design {self.design.name!r}")
        clash = set(self.skeleton.elements) & self.placed
        if clash:
            raise ValueError(f"elements {sorted(clash)} are both placed and in the skeleton")
        missing = {r.name for r in self.fleet.robots} - set(self.start)
        if missing:
            raise ValueError(f"no start configuration for {sorted(missing)}")

    def with_hint(self, place_hint: Mapping[str, Array] | None) -> BoundProblem:
        """The same problem with a configuration that places the last element."""
        return replace(self, place_hint=place_hint)

    def next(self, skeleton: Iterable[str], start: Mapping[str, Array]) -> BoundProblem:
        """The following subgoal: this skeleton placed, a new skeleton, a new start."""
        return replace(
            self,
            placed=self.placed | frozenset(self.skeleton.elements),
            skeleton=Skeleton(tuple(skeleton)),
            start={k: np.asarray(v, dtype=float).copy() for k, v in start.items()},
            place_hint=None,
        )


def make_problem(
    design: Design,
    skeleton: Iterable[str],
    placed: Iterable[str] = (),
    *,
    fleet: Fleet | None = None,
    scene: Scene | None = None,
    workspace: Workspace | None = None,
    start: Mapping[str, Array] | None = None,
) -> BoundProblem:
    """A bound problem with defaults: the default fleet, a fresh scene, the fleet's home."""
    if workspace is not None:
        fleet, scene = workspace.fleet, workspace.scene
    fleet = fleet or load_fleet(design)
    scene = scene or Scene(design, fleet)
    workspace = workspace or Workspace(design, fleet, scene)
    return BoundProblem(
        design,
        frozenset(placed),
        Skeleton(tuple(skeleton)),
        fleet,
        scene,
        dict(start) if start is not None else fleet.home(),
        None,
        workspace,
    )
