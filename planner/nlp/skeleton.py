"""The skeleton of a subgoal as the NLPs read it (paper eq. (3), Tables I–II).

The skeleton, its actions and their names belong to the symbolic domain, which finds them
(:mod:`planner.logic`); they are defined there and named here for the NLP layer
(:mod:`planner.nlp.construction`, the bounds), which builds its phases and switches over them.
"""

from __future__ import annotations

from planner.logic import ELEMENT_ACTIONS as ELEMENT_ACTIONS
from planner.logic import Action as Action
from planner.logic import ActionName as ActionName
from planner.logic import Skeleton as Skeleton

__all__ = ["ELEMENT_ACTIONS", "Action", "ActionName", "Skeleton"]
