"""The KOMO-style NLP core (paper §III-A/B; Toussaint, KOMO): builder, features, construction NLPs.

:mod:`planner.nlp.komo` is the generic builder (phases × waypoints, agents' joint variables,
costs, named constraint rows, IPOPT); :mod:`planner.nlp.construction` the P_pose / P_seq
problems of a construction skeleton (:class:`planner.logic.Skeleton`, eq. (3), Tables I–II);
:mod:`planner.nlp.solve` one attempt (guess, obstacle slots, solve, exact check by coal).
"""

from planner.nlp.construction import ConstructionNlp as ConstructionNlp
from planner.nlp.construction import NlpShape as NlpShape
from planner.nlp.construction import build_construction_nlp as build_construction_nlp
from planner.nlp.komo import AgentVars as AgentVars
from planner.nlp.komo import KomoBuilder as KomoBuilder
from planner.nlp.komo import KomoNlp as KomoNlp
from planner.nlp.komo import KomoSolution as KomoSolution
from planner.nlp.solve import AttemptReport as AttemptReport
from planner.nlp.solve import ConstructionAttempt as ConstructionAttempt
from planner.nlp.solve import ConstructionTask as ConstructionTask
from planner.nlp.workspace import Workspace as Workspace

__all__ = [
    "AgentVars",
    "AttemptReport",
    "ConstructionAttempt",
    "ConstructionNlp",
    "ConstructionTask",
    "KomoBuilder",
    "KomoNlp",
    "KomoSolution",
    "NlpShape",
    "Workspace",
    "build_construction_nlp",
]
