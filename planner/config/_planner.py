"""The root of the planner's configuration (:class:`PlannerConfig`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from planner.config._horizon import HorizonConfig
from planner.config._nlp import NlpConfig
from planner.config._paths import PathsConfig
from planner.config._restarts import RestartConfig
from planner.config._scene import SceneConfig
from planner.config._search import SearchConfig
from planner.config._stability import StabilityConfig


@dataclass(frozen=True)
class PlannerConfig:
    """Everything the planner can be told, passed as one value."""

    scene: SceneConfig = field(default_factory=SceneConfig)
    """The collision world."""

    nlp: NlpConfig = field(default_factory=NlpConfig)
    """The NLP builder shared by P_pose, P_seq and (its compile directory) P_full."""

    pose: RestartConfig = field(default_factory=lambda: RestartConfig(t_max=2.0))
    """Restarts of P_pose (the final configuration)."""

    seq: RestartConfig = field(default_factory=RestartConfig)
    """Restarts of P_seq (the switching configurations)."""

    stability: StabilityConfig = field(default_factory=StabilityConfig)
    """The statics behind ψ_statics and P_stab's equilibrium check."""

    search: SearchConfig = field(default_factory=SearchConfig)
    """The subgoal search: P_stab's scoring, B', the way-in look-ahead."""

    horizon: HorizonConfig = field(default_factory=HorizonConfig)
    """The receding horizon: n_h, the budgets, going back."""

    paths: PathsConfig = field(default_factory=PathsConfig)
    """The path bounds P_full and P_RRT."""
