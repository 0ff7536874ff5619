"""What the bounds of one design and fleet reuse: compiled NLPs, IK solvers, obstacle hulls.

Compiling an NLP takes about a second; solving one takes milliseconds. A :class:`Workspace`
compiles each skeleton shape once (§III-B bounds are solved for every element with the same
shape) and keeps the world-frame polytopes of the elements at their targets. It is a cache, not
part of any bound's inputs: two workspaces give the same answers.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np

from planner.config import NlpConfig
from planner.design import Design
from planner.meshes import ElementMeshes
from planner.nlp.construction import BoundKind, ConstructionNlp, NlpShape, build_construction_nlp
from planner.nlp.ik import InverseKinematics
from planner.nlp.instance import Polytope, box_polytope, element_polytope
from planner.robots.fleet import Fleet
from planner.robots.reach import Reach, reach_of, unreachable
from planner.scene import Scene

log = logging.getLogger(__name__)

T = TypeVar("T")


@dataclass(eq=False)
class Workspace:
    """Caches of one design, fleet and scene (not thread-safe)."""

    design: Design
    fleet: Fleet
    scene: Scene
    _nlps: dict[tuple[NlpShape, NlpConfig], ConstructionNlp] = field(default_factory=dict)
    _ik: dict[str, InverseKinematics] = field(default_factory=dict)
    _polytopes: dict[str, Polytope] = field(default_factory=dict)
    _unreachable: dict[str, str] | None = None
    _reaches: dict[str, Reach] | None = None
    _meshes: ElementMeshes | None = None
    _memo: dict[object, Any] = field(default_factory=dict)

    def memo(self, key: object, make: Callable[[], T]) -> T:
        """What ``make()`` returns, computed once per workspace under ``key``.

        The one place where the layers above the NLPs (the path bounds' compiled phase NLPs,
        the restarts' tool rings) keep what they derive from this design and fleet, so that
        it lives and dies with the workspace rather than in module state. ``key`` names the
        owner (a type, or a tuple starting with one) so two callers cannot collide.
        """
        if key not in self._memo:
            self._memo[key] = make()
        return self._memo[key]

    @property
    def meshes(self) -> ElementMeshes:
        """The elements' exact triangle meshes (built on first use), for touches."""
        if self._meshes is None:
            self._meshes = ElementMeshes(self.design)
        return self._meshes

    def shape(self, kind: BoundKind, n_elements: int, cfg: NlpConfig) -> NlpShape:
        """The NLP shape for a skeleton of ``n_elements`` of this design."""
        hulls = self.scene.hulls.values()
        n_v = max(len(h.vertices) for h in hulls)
        n_f = max(len(h.planes) for h in hulls)
        return NlpShape(
            kind,
            n_elements,
            min(cfg.max_vertices, n_v),
            min(cfg.max_faces, max(n_f, 6)),
            cfg.obstacle_slots,
            cfg.element_slots,
            cfg.robot_pairs,
            cfg.element_capsules,
            slot_faces=cfg.slot_faces,
            lift_keeps_off_ground=self._lift_keeps_off_ground(cfg),
        )

    def _lift_keeps_off_ground(self, cfg: NlpConfig) -> bool:
        """Do postLift (every vertex this high above the stock floor) and preHandover (this
        high above its place at the target) keep a carried element above the ground?"""
        ground = self.scene.ground_z
        lowest = min(float(e.aabb_world[0, 2]) for e in self.design.elements)
        stock = float(self.design.site.stock_center[2])
        return stock + cfg.lift_clearance >= ground and lowest + cfg.handover_clearance >= ground

    def construction(self, shape: NlpShape, cfg: NlpConfig) -> ConstructionNlp:
        """The compiled NLP of a shape (compiled on first use)."""
        key = (shape, cfg)
        if key not in self._nlps:
            t0 = time.perf_counter()
            self._nlps[key] = build_construction_nlp(self.fleet, shape, cfg)
            log.info("compiled %s in %.2f s", shape, time.perf_counter() - t0)
        return self._nlps[key]

    def ik(self, agent: str) -> InverseKinematics:
        """The compiled IK problem of an agent."""
        if agent not in self._ik:
            self._ik[agent] = InverseKinematics.of(self.fleet.robot(agent))
        return self._ik[agent]

    def polytope(self, element_id: str) -> Polytope:
        """An element's hull at its target pose."""
        if element_id not in self._polytopes:
            T = self.design.element(element_id).T_world_element
            self._polytopes[element_id] = element_polytope(self.scene, element_id, T)
        return self._polytopes[element_id]

    def keep_outs(self) -> list[Polytope]:
        """The site's keep-out boxes."""
        return [box_polytope(name, box) for name, box in self.scene.keep_out_boxes.items()]

    def reaches(self) -> dict[str, Reach]:
        """Each agent's tool box."""
        if self._reaches is None:
            self._reaches = {r.name: reach_of(r) for r in self.fleet.robots}
        return self._reaches

    def unreachable(self) -> dict[str, str]:
        """Element id → why no skeleton can place it with this fleet (necessary conditions)."""
        if self._unreachable is None:
            self._unreachable = unreachable(self.fleet, self.design, self.reaches())
        return self._unreachable

    def target_box(self, element_id: str) -> np.ndarray:
        """(2, 3) bounding box of an element's hull at its target."""
        return self.polytope(element_id).box
