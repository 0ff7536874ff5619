"""The path bounds of §IV-F: P_full (§III-B, n_t waypoints per phase), P_RRT (§IV-D) and how
:func:`planner.paths.plan_paths` combines them."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class FullConfig:
    """P_full's discretisation, NLP and exact check (lengths in m, times in s); its phase NLPs
    are compiled where the construction NLPs are (:attr:`NlpConfig.compile_dir`)."""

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

    ipopt_options: tuple[tuple[str, Any], ...] = ()
    """Further IPOPT options (name, value), e.g. (("mu_strategy", "adaptive"),)."""

    collision_curvature: bool = True
    """Give IPOPT the curvature of the clearance rows (half-spaces, crane against mobile
    robot, self-collision) in the Hessian of the Lagrangian; False leaves it out (see
    :class:`planner.config.NlpConfig`'s field of the same name)."""


@dataclass(frozen=True)
class RrtConfig:
    """P_RRT's budget and OMPL settings (lengths in scaled joint units ≈ metres)."""

    phase_time: float = 10.0
    """Budget (s) of RRT-Connect for one phase (eq. (4) is solved phase by phase)."""

    t_max: float = 30.0
    """Budget (s) of one call for all its phases."""

    range: float = 1.5
    """RRT-Connect's largest extension step."""

    resolution: float = 0.05
    """OMPL checks motions at states this far apart; the found path is then checked exactly
    at ``check_step`` (and the smoothing solve keeps its clearance)."""

    fine_resolution: float = 0.02
    """When the exact check finds the path grazing something between OMPL's states, the
    phase is planned again at this resolution in what is left of its budget (2.5 times the
    checks per motion: not the first try; on the pavilion a path at 0.05 grazed a neighbour
    by 5–10 mm, and its smoothing then failed)."""

    simplify_time: float = 0.3
    """Budget (s) of the greedy shortcuts (:func:`shortcut`): short, since the smoothing solve
    of P_full does the smoothing (§IV-F); shortcuts only give it a straighter start. (OMPL's own
    simplifier — random shortcuts, then B-spline smoothing — spent its whole budget in every
    phase and more than half of P_RRT's time on the pavilion's first 50 elements.)"""

    check_step: float = 0.02
    """The exact check of the found path (see :class:`planner.bounds.full.PathChecker`)."""

    seed: int = 0
    """Seed of OMPL's generator (set once per process, before the first planner)."""


@dataclass(frozen=True)
class PathsConfig:
    """The path bounds of §IV-F."""

    full: FullConfig = field(default_factory=FullConfig)
    """P_full and its smoothing solve."""

    rrt: RrtConfig = field(default_factory=RrtConfig)
    """P_RRT."""

    rrt_trees: int = 2
    """Trees RRT-Connect may grow for a phase whose found path grazes something (the exact
    check's finer sampling) and whose smoothing then fails: each new tree is another random
    path (OMPL's generator moves on). Phases where RRT-Connect found nothing in its budget
    are not tried again. On the pavilion's first 50 parts the place of seg-125 failed so in
    one run and not in another, by the generator's state alone."""
