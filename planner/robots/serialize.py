"""A fleet as a robot-file mapping with every design reference resolved, and back (§V-B).

A plan embeds its fleet this way (``Plan.robots``, written by :mod:`planner.paths` and
:mod:`planner.horizon`), so a plan's readers (the export, the review) rebuild the same robots
without the robot file, whatever the design.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from planner.design import Design
from planner.robots.fleet import Fleet, parse_fleet, resolve_fleet


def fleet_to_dict(fleet: Fleet) -> dict[str, Any]:
    """The fleet as a robot file (``montage.robots/1`` mapping) with every design ref resolved.

    A plan embeds it (``Plan.robots``) so it replays without the robot file: the numbers are
    those the fleet was resolved with, so :func:`fleet_from_dict` gives the same robots for any
    design.
    """
    values = fleet.extent.as_dict()

    def resolve(x: Any) -> Any:
        if isinstance(x, dict):
            if "ref" in x and set(x) <= {"ref", "times", "plus"}:
                return float(x.get("times", 1.0)) * values[x["ref"]] + float(x.get("plus", 0.0))
            return {k: resolve(v) for k, v in x.items()}
        if isinstance(x, list):
            return [resolve(v) for v in x]
        return x

    out: dict[str, Any] = resolve(fleet.spec.model_dump(mode="json", exclude_none=True))
    # Every joint's limits are written out, defaults included, so a replay reads the speeds
    # the plan was timed with; the words say which of them were assumed.
    for robot, data in zip(fleet.robots, out["robots"], strict=True):
        for i, joint in enumerate(data["joints"]):
            joint["velocity"] = float(robot.limits.velocity[i])
            joint["acceleration"] = float(robot.limits.acceleration[i])
    out["assumed"] = list(fleet.assumed)
    return out


def fleet_from_dict(data: Mapping[str, Any], design: Design) -> Fleet:
    """The fleet of a robot file mapping (as written by :func:`fleet_to_dict`) for a design."""
    return resolve_fleet(parse_fleet(dict(data), name="plan robots"), design)
