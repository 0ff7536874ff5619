"""The receding horizon (paper §IV-B, §V-D.2; :mod:`planner.horizon`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class HorizonConfig:
    """The receding horizon and its going back (:func:`planner.horizon.run_horizon`)."""

    n_max: int = 1
    """The largest horizon n_h (the paper compares 1 to 4)."""

    t_subgoal: float = 60.0
    """Budget of one subgoal, s; a subgoal that runs out fails at this n_h."""

    t_total: float = float("inf")
    """Budget of the whole run, s (inf: none)."""

    paths: bool = True
    """Plan the motions between switches (P_full / P_RRT, :class:`PathsConfig`) — False keeps
    P_seq's switching configurations only."""

    backtracks: int = 12
    """How often the run may go back (:func:`planner.backtrack.going_back`; 0: never)."""

    backtrack_depth: int = 20
    """How many steps back it may go at most."""

    backtracks_per_part: int = 2
    """How often it may go back for one element."""
