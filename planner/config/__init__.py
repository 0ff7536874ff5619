"""The planner's configuration: one frozen, nested value, :class:`PlannerConfig`.

Every setting of the planner has one home here, with a docstring saying what it does and why
its default; the engine takes the root or one of its branches as a value and builds none of
its own. Lengths in metres, angles in radians, times in seconds.

::

    PlannerConfig
    ├── scene: SceneConfig          the collision world (planner.scene)
    ├── nlp: NlpConfig              the KOMO-style NLPs and where they are compiled
    ├── pose: RestartConfig         P_pose's restarts
    ├── seq: RestartConfig          P_seq's restarts
    ├── stability: StabilityConfig  the statics (planner.stability)
    ├── search: SearchConfig        one subgoal (planner.search)
    │   ├── stab: StabConfig        P_stab (planner.bounds.stab)
    │   └── way_in: WayInConfig     the look-ahead (planner.bounds.wayin)
    ├── horizon: HorizonConfig      the receding horizon (planner.horizon)
    └── paths: PathsConfig          the path bounds (planner.paths)
        ├── full: FullConfig        P_full (planner.bounds.full)
        └── rrt: RrtConfig          P_RRT (planner.bounds.rrt)

The replay of :mod:`planner.verify` has its own :class:`planner.verify.VerifyConfig`: it is a
second opinion on a plan and shares none of these settings.
"""

from planner.config._horizon import HorizonConfig as HorizonConfig
from planner.config._nlp import NlpConfig as NlpConfig
from planner.config._paths import FullConfig as FullConfig
from planner.config._paths import PathsConfig as PathsConfig
from planner.config._paths import RrtConfig as RrtConfig
from planner.config._planner import PlannerConfig as PlannerConfig
from planner.config._restarts import RestartConfig as RestartConfig
from planner.config._scene import SceneConfig as SceneConfig
from planner.config._search import PsiKind as PsiKind
from planner.config._search import SearchConfig as SearchConfig
from planner.config._search import StabConfig as StabConfig
from planner.config._search import WayInConfig as WayInConfig
from planner.config._stability import StabilityConfig as StabilityConfig

__all__ = [
    "FullConfig",
    "HorizonConfig",
    "NlpConfig",
    "PathsConfig",
    "PlannerConfig",
    "PsiKind",
    "RestartConfig",
    "RrtConfig",
    "SceneConfig",
    "SearchConfig",
    "StabConfig",
    "StabilityConfig",
    "WayInConfig",
]
