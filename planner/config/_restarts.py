"""Stochastic restarts of P_pose and P_seq (§IV-E, §V-D.4)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class RestartConfig:
    """Stochastic restarts of one bound (§IV-E, §V-D.4) under a time budget t_max."""

    t_max: float = 5.0
    """Budget for all attempts, in seconds of this process's CPU (not wall-clock, so the
    answer does not depend on what else runs on the machine); a bound with no solution by
    then is infeasible."""

    max_attempts: int = 200
    """Upper bound on attempts even within t_max."""

    sample_region: Literal["ring", "square"] = "ring"
    """Where the mobile robot's base translation is sampled, uniformly (§V-D.4; the crane is
    not randomised): ``ring`` — the annulus around the target at the horizontal distances the
    robot's tool reaches from its base (:func:`planner.bounds.restarts.tool_ring`), positions
    whose chassis would stand on a placed element or keep-out zone drawn again; ``square`` —
    the square of half width ``sample_half_width`` around the target, as in the paper."""

    sample_half_width: float = 3.0
    """Half width (m) of the ``square`` sample region."""

    base_radius: float | None = None
    """Radius (m) of the mobile robot's chassis on the floor, for the ``ring``'s redraws; None:
    from the robot's shapes (:func:`planner.bounds.restarts.chassis_radius`; 0.78 m for the
    default fleet's 1.2 × 1.0 m chassis)."""

    seed: int = 0
    """Seed of the restart sampler (a bound with the same inputs gives the same answer)."""

    sample_first: bool = False
    """Sample the mobile robot's base from the first attempt on, instead of starting from the
    hint: another solution than the hinted one (a path restart, when the hinted handover
    admits no path)."""
