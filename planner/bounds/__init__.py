"""The bounds of the hierarchy (5) (paper §III-B, §IV-F): each ``(problem, config, deadline)``.

This package holds the shared interface (:mod:`planner.bounds.base`) and the bounds built on
the KOMO-style NLPs: P_pose (:func:`pose_bound`) and P_seq (:func:`seq_bound`).
"""

from planner.bounds.base import BoundFailure as BoundFailure
from planner.bounds.base import BoundResult as BoundResult
from planner.bounds.base import BoundStatus as BoundStatus
from planner.bounds.pose import pose_bound as pose_bound
from planner.bounds.seq import seq_bound as seq_bound

__all__ = [
    "BoundFailure",
    "BoundResult",
    "BoundStatus",
    "pose_bound",
    "seq_bound",
]
