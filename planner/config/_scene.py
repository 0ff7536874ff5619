"""The collision world's tolerances (:mod:`planner.scene`)."""

from __future__ import annotations

from dataclasses import dataclass

from planner import constants as K


@dataclass(frozen=True)
class SceneConfig:
    """The collision world (:mod:`planner.scene`)."""

    penetration_tolerance: float = 3e-3
    """A robot shape may overlap another object by this much (m) before it counts as a
    collision: coal's security margin is set to its negative, so touching is not colliding."""

    element_tolerance: float = K.PENETRATION_TOLERANCE
    """The same for an element against a placed element or the ground (m): elements resting on
    their neighbours at a contact face touch, and the design loader accepts overlaps up to
    this depth as touching."""

    grasp_tolerance: float = 2e-3
    """A tool may go this far (m) into the element it holds: it touches it, it does not
    penetrate it (issue 24). The touch rows of P_seq and P_pose keep every tool capsule within
    it of the touched face (:mod:`planner.nlp.grasp`), and this world checks the tool shapes
    against the held element's hull with it."""

    segment_resolution: float = 0.02
    """Largest step (∞-norm of the joint change, m or rad) between two configurations checked
    along a straight segment."""
