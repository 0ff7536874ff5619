"""When a tool touching an element is contact, not collision: the rule of the path bounds'
exact check (the independent replay, ``planner/verify/``, has its own: a tool may touch an
element and sink into it no more than 2 mm).

A tool overlaps the element it takes or lets go of while it is in contact with it around that
instant (a hook resting on a sloping face sinks into it): such a run of states
(:func:`contact_run`) is no collision, as long as the tool sinks no more than
:data:`CONTACT_SLACK` deeper than at that instant, measured by the exact signed distance of
:func:`tool_distance`. The path bounds (:mod:`planner.bounds.full`) and P_RRT's sampler
through them apply it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from planner.meshes import CollisionGeometry, ElementMeshes
from planner.robots.fleet import Robot

Array = NDArray[np.float64]

#: Next to the instant a tool takes or lets go of something, it may sink into it this much (m)
#: deeper than it does at that instant (an approach tilted within the grasp's approach angle);
#: deeper is a collision, however contiguous the run. The replay's rule, which the path bounds'
#: exact check (``planner.bounds.full``) and P_RRT's sampler through it share.
CONTACT_SLACK = 0.01


def tool_distance(
    meshes: ElementMeshes,
    geometry: CollisionGeometry,
    robot: Robot,
    shape: str,
    q: Array,
    element: str,
    T_element: Array,
) -> float:
    """Signed distance (m; ≤ 0 overlapping) between a robot shape at joint values ``q`` and an
    element's mesh at ``T_element``."""
    s = next(s for s in robot.shapes if s.name == shape)
    T = robot.kinematics.body_poses(q)[s.link] @ s.T_link_shape
    return meshes.shape_distance(geometry, T, element, T_element)


def contact_run(
    origin: int, direction: int, n: int, in_contact: Callable[[int], bool]
) -> list[int]:
    """States ``origin``, ``origin + direction``, … of a tool's contact run: from the state
    of an instant it takes or lets go of something, for as long as it stays in contact.

    The rule of the path bounds' exact check (``planner.bounds.full``):
    a tool may overlap what it takes or lets go while it is in contact with it around that
    instant. In contact is each caller's ``in_contact(i)``: overlapping, or within the touch
    band — a tool touching a face 2 mm deep is in contact, though it collides with nothing.
    """
    run = [origin]
    i = origin + direction
    while 0 <= i < n and in_contact(i):
        run.append(i)
        i += direction
    return run
