"""Static stability of partial structures: ψ_neighbors, ψ_statics, temporary support.

The stability bound P_stab of the paper (§IV-C) and its two stability functions (§V-D.3):
:func:`psi_neighbors`, and ψ_statics by :class:`StaticsModel` (rigid-block equilibrium for dry
contacts, elastic joints with capacities for connected ones), plus where a state that cannot
stand needs temporary support (:meth:`StaticsModel.needed_support`).
"""

from planner.stability.interfaces import StaticsGeometry as StaticsGeometry
from planner.stability.interfaces import statics_geometry as statics_geometry
from planner.stability.model import State as State
from planner.stability.model import StaticsModel as StaticsModel
from planner.stability.neighbors import floating_candidates as floating_candidates
from planner.stability.neighbors import psi_neighbors as psi_neighbors
from planner.stability.results import ContactForce as ContactForce
from planner.stability.results import StabilityResult as StabilityResult
from planner.stability.results import SupportPoint as SupportPoint
from planner.stability.results import SupportResult as SupportResult
from planner.stability.results import UnknownElementError as UnknownElementError

__all__ = [
    "ContactForce",
    "StabilityResult",
    "State",
    "StaticsGeometry",
    "StaticsModel",
    "SupportPoint",
    "SupportResult",
    "UnknownElementError",
    "floating_candidates",
    "psi_neighbors",
    "statics_geometry",
]
