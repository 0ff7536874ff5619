"""The statics behind ψ_statics and the stability bound P_stab (paper §IV-C, §V-D.3;
:mod:`planner.stability`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class StabilityConfig:
    """How ψ_statics is computed and when a partial structure counts as standing.

    Capacities of connected interfaces are per contact (one bolted, screwed or glued joint
    between two neighbouring parts). The defaults are an order of magnitude for a screwed timber
    plate joint along a 1–2 m cassette edge (about 50 kN of fastener tension over a lever of
    about 0.4 m): set them per design from the connection's actual resistance.
    """

    gravity: float = 9.81
    """Gravitational acceleration, m/s², acting along -z."""

    friction: float | None = None
    """Friction coefficient μ of dry interfaces; ``None`` takes ``design.structure.friction``."""

    friction_facets: int = 8
    """Sides of the pyramid that linearises the friction cone at each contact vertex. The
    pyramid is inscribed in the cone (its edges lie on the cone), so it never allows more
    friction than μ: in a direction across a facet it allows μ·cos(π/N), μ/√2 with 4 facets,
    0.924 μ with the default 8 (each facet is one LP column per contact vertex)."""

    fix_supports: bool = True
    """True: every element with ``support`` (marked, or resting on the ground) is fixed, as in
    compas_assembly. False: only marked supports without a ground contact are fixed, and an
    element on the ground bears on it through its ground interfaces (and can topple)."""

    joints_as_connected: bool = True
    """Treat contacts of kind ``joint`` (joinery the meshes leave out, stand-in interface with no
    bearing area) as connected whatever their ``model``: a point contact without the joinery
    cannot be a dry bearing face."""

    tension_tolerance: float = 1e-4
    """A dry state is stable when the tension its best equilibrium needs is at most this share
    of its free parts' weight (ψ_dry ≤ tolerance); absorbs LP round-off, far below any real
    tension a block could carry."""

    support_penalty: float = 1e3
    """Cost of an external force on a part (per unit force, relative to 1 per unit tension) in
    the ψ_dry LP: it keeps every LP feasible while preferring any tension over holding a part."""

    tension_capacity: float = 50e3
    """Tension a connected interface carries, N (compression through the bearing is free)."""

    shear_capacity: float = 50e3
    """In-plane force a connected interface carries in each tangent direction, N."""

    moment_capacity: float = 20e3
    """Bending moment a connected interface carries about each in-plane axis, N·m."""

    torsion_capacity: float = 20e3
    """Moment a connected interface carries about its normal, N·m."""

    plastic_redistribution: bool = False
    """False: a connected state stands when its elastic joint wrenches stay within capacity
    (brittle joints, conservative). True: when some equilibrium within capacity exists
    (lower-bound theorem, for ductile joints that redistribute before they fail)."""

    psi_threshold: float = math.inf
    """The bound's threshold on ψ, in ψ's unit (tension ratio for dry states, N·m per part for
    connected ones): a state with ψ above it is rejected even if it stands (§V-D.3)."""

    locate_failures: bool = True
    """Name the failing parts of an unstable dry state: a second LP (least external support,
    no tension). Off, an unstable state reports no parts and costs one LP instead of two (the
    planner's ranking of candidates needs ψ only)."""

    support_tolerance: float = 1e-6
    """An external support force below this share of the state's weight counts as zero."""

    support_reweight_iterations: int = 2
    """Rounds of reweighted-L1 (weights 1/(|s|+ε)) that make the support set sparse before the
    greedy pruning makes it irreducible."""

    lp_solver: Literal["piqp", "highs"] = "piqp"
    """LP backend: ``piqp`` (CasADi's PIQP, a sparse interior-point method: fast on large dry
    states, no warm start) or ``highs`` (HiGHS dual simplex, hot-started from the previous
    state's basis: vertex solutions, slower on large dry states). See lp.py."""

    time_limit: float = 10.0
    """Upper bound on one LP solve, s (a deadline passed to a call shortens it)."""

    def __post_init__(self) -> None:
        if self.friction_facets < 3:
            raise ValueError("friction_facets must be at least 3 to bound the tangent plane")
        if self.friction is not None and self.friction < 0:
            raise ValueError("friction must be non-negative")
        for name in ("tension_capacity", "shear_capacity", "moment_capacity", "torsion_capacity"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive")
