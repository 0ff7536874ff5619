"""P_full's options and named constants (paper §III-B: n_t waypoints per phase; §IV-F).

Owns :class:`FullConfig` — the discretisation, the phase NLP's slots and IPOPT options, the
exact check's spacing — and the constants of the exact check and of the solver, each with the
reason for its value.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class FullConfig:
    """P_full's discretisation, NLP and exact check (lengths in m, times in s)."""

    steps: int = 10
    """n_t: waypoints per phase (the phase's end is the last)."""

    smooth_steps: int = 16
    """n_t of the smoothing solve that starts from an RRT path (§IV-F). RRT paths bend more
    than the line or a detour: at ``steps`` waypoints (where the compiled phase NLP would serve)
    their corners are cut coarsely and the smoothing solve fails more often; the extra
    waypoints cost time only in this rarely run solve."""

    margin: float = 0.02
    """Clearance (m) the NLP keeps between robots, held element and obstacles."""

    robot_slots: int = 8
    """(Capsule, obstacle) pairs per step and moving agent."""

    element_slots: int = 3
    """Obstacles per step the held element is kept clear of."""

    element_capsules: int = 4
    """Robot capsules per step kept clear of the element (held, or waiting at the stock)."""

    robot_pairs: int = 3
    """(Crane capsule, mobile capsule) pairs per step."""

    prefilter: float = 1.0
    """A pair enters a slot when its distance in the current iterate is below this (m)."""

    contact_steps: int = 4
    """Steps next to a fixed end in which a pair closer than ``margin`` at that end keeps only
    the clearance it has there (a touch, neighbours at the target). Four of ten: a part set
    down into a gap between placed neighbours is beside them for more than the last fifth of
    its descent; with fewer, steps of that descent would have to keep the full margin from
    neighbours the part is nearer than that, and the place phase would be infeasible."""

    check_step: float = 0.02
    """The exact check's spacing: no robot or element point moves more than this (m) between
    two checked states."""

    max_refinements: int = 3
    """Re-solves per phase after the exact check found a pair the NLP did not carry."""

    ipopt_max_iter: int = 300
    """IPOPT's iteration limit per solve."""

    ipopt_max_time: float = 3.0
    """IPOPT's CPU-time limit per solve (s): CPU, not wall, so that a loaded machine gives
    the same answers as an idle one; the wall-time limit is four times that."""

    ipopt_tol: float = 1e-6
    """IPOPT's convergence and constraint-violation tolerance."""

    t_max: float = 30.0
    """Budget (s) of one call for all phases; a phase unsolved by then is infeasible."""

    compile_dir: str | None = None
    """Compile the phase NLPs of ``steps`` waypoints to machine code there (C, by the
    system's compiler; cached by the hash of their code, see :meth:`planner.nlp.komo.
    KomoBuilder.build`); None runs them in CasADi's virtual machine. Compiling takes minutes
    per phase shape, so the rarely needed smoothing NLPs (``smooth_steps``) always run in the
    virtual machine."""

    ipopt_options: tuple[tuple[str, Any], ...] = ()
    """Further IPOPT options (name, value), e.g. (("mu_strategy", "adaptive"),)."""

    collision_curvature: bool = True
    """Give IPOPT the curvature of the clearance rows (half-spaces, crane against mobile
    robot, self-collision) in the Hessian of the Lagrangian; False leaves it out (see
    :class:`planner.config.NlpConfig`'s field of the same name)."""


#: Beyond this distance (m) from what moves, nothing is looked at by the clearance bound of
#: the exact check: a state that far from everything lets it skip 25 cm of motion at once.
CLEARANCE_HORIZON = 0.5

#: States of a motion the scene checks in one batch (:meth:`planner.bounds.full.check.
#: PathChecker.valid_motion`): a motion that fails early is not checked to its end.
MOTION_CHUNK = 10

#: An iterate whose rows are violated by at most this much (m, or m² for the robot pairs) is
#: judged by the exact check like a converged one: the rows are conservative stand-ins for
#: the geometry, and IPOPT often stops at its time limit a fraction of a millimetre short
#: when an element settles between its neighbours.
NEAR_FEASIBLE = 1e-3

#: A refinement that leaves the exact check finding only pairs it found before, each at least
#: this share of its depth then, stops the phase: the NLP carried them and could not clear
#: them (its rows sample the geometry), so more solves only cost time before P_RRT.
STAGNATION = 0.5
