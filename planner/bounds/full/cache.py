"""What the path bounds of a run reuse: compiled phase NLPs, meshes, checkers, outlines.

Owns :class:`PathCache` and the caches by workspace. P_full (paper §III-B) builds one phase NLP
per shape and P_RRT (§IV-D) and P_full check with the same exact checker; the subgoals of a run
share a workspace, so they share these. A cache changes no answer.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.bounds.full.check import PathChecker
from planner.bounds.full.distances import _Distances
from planner.bounds.full.nlp import PhaseNlp, PhaseShape, build_phase_nlp
from planner.bounds.route import footprint
from planner.config import FullConfig
from planner.design import Design
from planner.meshes import ElementMeshes
from planner.problem import BoundProblem
from planner.robots.fleet import Fleet

Array = NDArray[np.float64]
log = logging.getLogger(__name__)


@dataclass(eq=False)
class PathCache:
    """What the path bounds of one design, fleet and scene reuse: compiled phase NLPs, meshes.

    A cache, not an input: two caches give the same answers (not thread-safe).
    """

    problem_workspace: Any
    meshes: ElementMeshes
    _nlps: dict[tuple[PhaseShape, FullConfig, str | None], PhaseNlp] = field(default_factory=dict)
    _checkers: dict[int, PathChecker] = field(default_factory=dict)
    _dist: _Distances | None = None
    _outlines: dict[tuple[str, float], Array | None] = field(default_factory=dict)

    def outline(self, design: Design, eid: str, below: float) -> Array | None:
        """The floor outline of an element's part below a height (computed once)."""
        key = (eid, round(below, 3))
        if key not in self._outlines:
            e = design.element(eid)
            self._outlines[key] = footprint(
                np.asarray(e.vertices_world), np.asarray(e.faces), below
            )
        return self._outlines[key]

    @classmethod
    def of(cls, problem: BoundProblem) -> PathCache:
        """The cache of the workspace of a problem (made on first use).

        Held by the problem's :class:`planner.nlp.workspace.Workspace` (its ``memo``), so it
        goes with it: the subgoals of one run share a workspace, and a phase NLP takes
        seconds to build. A cache changes no answer.
        """
        ws = problem.workspace
        return ws.memo(cls, lambda: cls(ws, ws.meshes))

    def nlp(
        self, fleet: Fleet, shape: PhaseShape, opt: FullConfig, compile_dir: str | None
    ) -> PhaseNlp:
        """The NLP of a phase shape (built on first use; compiled in ``compile_dir``, see
        :func:`build_phase_nlp`)."""
        key = (shape, opt, compile_dir)
        if key not in self._nlps:
            t0 = time.perf_counter()
            self._nlps[key] = build_phase_nlp(fleet, shape, opt, compile_dir)
            log.info("built P_full phase NLP %s in %.2f s", shape.moving, time.perf_counter() - t0)
        return self._nlps[key]

    def distances(self, problem: BoundProblem) -> _Distances:
        """The coal distances of a problem's world (one per problem)."""
        if self._dist is None or self._dist.scene is not problem.scene:
            self._dist = _Distances(problem)
        return self._dist

    def checker(self, problem: BoundProblem) -> PathChecker:
        """The exact checker of a problem (one per problem)."""
        key = id(problem)
        if key not in self._checkers:
            self._checkers.clear()
            self._checkers[key] = PathChecker(problem, self.meshes, self.distances(problem))
        return self._checkers[key]
