"""P_seq: the switching configurations of a skeleton, jointly for both agents (paper §III-B).

The configurations at t = T, 2T, …, KT (K = 4 n_h: pick, liftUp, handover, place per element,
eq. (3)) with the constraints of Tables I–II — touch and stable grasps, postLift, the
handover above the target (preHandover), fitPose at the target — and collision avoidance at
every switch, solved as one NLP (:mod:`planner.nlp.construction`) and re-checked exactly by
coal. Warm-started from the previous subgoal (and from P_pose's final configuration when the
problem carries it); restarts sample the mobile robot's base translation (§V-D.4).
"""

from __future__ import annotations

from planner.bounds.base import BoundResult
from planner.bounds.restarts import construction_bound
from planner.config import PlannerConfig
from planner.deadline import Deadline
from planner.problem import BoundProblem


def seq_bound(problem: BoundProblem, config: PlannerConfig, deadline: Deadline) -> BoundResult:
    """P_seq with restarts under ``config.seq.t_max``; never raises for a planning failure."""
    return construction_bound(problem, "seq", config, config.seq, deadline)
