"""P_pose: only the final configuration of a skeleton (paper §III-B, [3]).

The final configuration x(KT) of both agents: the mobile robot touching the last element of
the skeleton at its target (a free grasp, Table I ``touch``), clear of everything placed
(the skeleton's earlier elements at their targets included), within its limits; the crane
anywhere valid. Necessary for P_seq: when no such configuration exists, no sequence does.
"""

from __future__ import annotations

from planner.bounds.base import BoundResult
from planner.bounds.restarts import construction_bound
from planner.config import PlannerConfig
from planner.deadline import Deadline
from planner.problem import BoundProblem


def pose_bound(problem: BoundProblem, config: PlannerConfig, deadline: Deadline) -> BoundResult:
    """P_pose with restarts under ``config.pose.t_max``; never raises for a planning failure."""
    return construction_bound(problem, "pose", config, config.pose, deadline)
