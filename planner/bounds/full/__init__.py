"""P_full: the full path of both agents over the K phases of a skeleton (paper §III-B, eq. (1)).

The path of (1) discretised with n_t waypoints per phase, initialised from the switching
configurations x^seq of P_seq (§IV-F): squared accelerations (f_path), continuity, the modes of
Tables I–II (who holds the element, with the grasp P_seq found), and collision avoidance of
both robots, the crane's rope and the held element against the placed elements, keep-outs and
the ground and against each other. The switching configurations stay where P_seq put them, so
every phase is a path between two fixed configurations (eq. (4)) and an NLP of its own.

The modules, in the order they build on each other:

* :mod:`~planner.bounds.full.constants` — the named constants (the options are
  :class:`planner.config.FullConfig`);
* :mod:`~planner.bounds.full.phases` — the phases of a skeleton (:func:`phases_of`);
* :mod:`~planner.bounds.full.distances` — the coal adapter (nearest points, clearance bound);
* :mod:`~planner.bounds.full.check` — the exact check of a path (:class:`PathChecker`);
* :mod:`~planner.bounds.full.nlp` — the phase NLP (:func:`build_phase_nlp`);
* :mod:`~planner.bounds.full.cache` — compiled NLPs and checkers of a run (:class:`PathCache`);
* :mod:`~planner.bounds.full.guess` — initial guesses (the line, the detour, resampling);
* :mod:`~planner.bounds.full.slots` — the pairs and planes of the NLP's collision rows;
* :mod:`~planner.bounds.full.solver` — one phase (:func:`solve_phase`);
* :mod:`~planner.bounds.full.api` — the bound (:func:`solve_full`, :func:`full_bound`).
"""

from planner.bounds.full.api import FullSolution as FullSolution
from planner.bounds.full.api import PathProblem as PathProblem
from planner.bounds.full.api import full_bound as full_bound
from planner.bounds.full.api import solve_full as solve_full
from planner.bounds.full.api import to_bound_result as to_bound_result
from planner.bounds.full.cache import PathCache as PathCache
from planner.bounds.full.check import PathChecker as PathChecker
from planner.bounds.full.check import PathHit as PathHit
from planner.bounds.full.constants import CLEARANCE_HORIZON as CLEARANCE_HORIZON
from planner.bounds.full.constants import MOTION_CHUNK as MOTION_CHUNK
from planner.bounds.full.constants import NEAR_FEASIBLE as NEAR_FEASIBLE
from planner.bounds.full.constants import STAGNATION as STAGNATION
from planner.bounds.full.guess import joint_scale as joint_scale
from planner.bounds.full.guess import resample as resample
from planner.bounds.full.guess import resample_legs as resample_legs
from planner.bounds.full.guess import rest_profile as rest_profile
from planner.bounds.full.guess import straight_path as straight_path
from planner.bounds.full.nlp import PhaseNlp as PhaseNlp
from planner.bounds.full.nlp import PhaseShape as PhaseShape
from planner.bounds.full.nlp import build_phase_nlp as build_phase_nlp
from planner.bounds.full.phases import MOVING as MOVING
from planner.bounds.full.phases import Phase as Phase
from planner.bounds.full.phases import phases_of as phases_of
from planner.bounds.full.solver import PhasePath as PhasePath
from planner.bounds.full.solver import solve_phase as solve_phase

__all__ = [
    "CLEARANCE_HORIZON",
    "MOTION_CHUNK",
    "MOVING",
    "NEAR_FEASIBLE",
    "STAGNATION",
    "FullSolution",
    "PathCache",
    "PathChecker",
    "PathHit",
    "PathProblem",
    "Phase",
    "PhaseNlp",
    "PhasePath",
    "PhaseShape",
    "build_phase_nlp",
    "full_bound",
    "joint_scale",
    "phases_of",
    "resample",
    "resample_legs",
    "rest_profile",
    "solve_full",
    "solve_phase",
    "straight_path",
    "to_bound_result",
]
