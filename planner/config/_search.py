"""The subgoal search (paper §IV-F, eq. (5)–(7)): P_stab's scoring and the way-in look-ahead
(:mod:`planner.search`, :mod:`planner.bounds.stab`, :mod:`planner.bounds.wayin`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

PsiKind = Literal["neighbors", "statics"]
"""The stability functions of §V-D.3."""


@dataclass(frozen=True)
class StabConfig:
    """How P_stab scores and filters (:func:`planner.bounds.stab.stab_bound`)."""

    psi: PsiKind = "neighbors"
    """Which stability function (§V-D.3)."""

    allow_support: bool = True
    """With ``statics``, keep unstable sequences as a last resort, flagged as needing temporary
    support (dry vaults are built on falsework), instead of failing."""

    threshold: float = float("inf")
    """With ``statics``, a stable state whose ψ exceeds this is inadmissible (inf: only
    stability counts)."""

    check_statics: bool = True
    """With ``neighbors``, still require every partial state to stand by the equilibrium
    analysis (the necessary condition), while ranking by ψ_neighbors. The paper's ψ_neighbors
    alone lets a block overhang on one neighbour."""


@dataclass(frozen=True)
class WayInConfig:
    """The way-in test (:mod:`planner.bounds.wayin`)."""

    enabled: bool = True
    """Run the look-ahead at all."""

    directions: int = 100
    """Unit vectors tried, spread evenly over the sphere (a Fibonacci lattice)."""

    distance: float = 0.3
    """How far (m) the part must travel clear: beyond its neighbours' thickness and the
    gripper's reach past it, short of parts across the shell."""

    step: float = 0.01
    """Spacing (m) of the tested poses along a direction (twice the element tolerance)."""

    narrow: int = 5
    """A part with fewer free directions than this is as good as shut in: when its motion then
    fails, the run goes back to before the placement that left it so
    (:func:`planner.backtrack.going_back`). A part with a single free direction of 100 gets no
    place motion within the RRT's budget, one with seven or more does: 5 lies between."""

    disassembly: bool = True
    """Also defer an order that leaves a nearby part stuck
    (:meth:`planner.bounds.wayin.WayIn.stuck`: no order of the rest gives it a wide way in),
    not only one that shuts it in at once."""

    seconds: float = 5.0
    """Budget (s) of the disassemblies of one order; past it, that order is looked at one step
    ahead only, and the verdicts found so far serve the next. A run takes the structure apart
    once before its first subgoal (about a minute on the pavilion); after that an order's
    disassembly costs milliseconds to a second."""


@dataclass(frozen=True)
class SearchConfig:
    """How one subgoal is searched (:func:`planner.search.solve_subgoal`)."""

    stab: StabConfig = field(default_factory=StabConfig)
    """The stability bound's settings."""

    min_candidates: int = 3
    """Expand at least this many orders before the ε rule may stop it."""

    max_candidates: int = 20
    """|B'| ≤ this (the paper's 20)."""

    epsilon: float = 0.5
    """ε₀ of the ε rule, in units of ψ."""

    expansion_nodes: int = 20_000
    """Node budget of the breadth-first expansion."""

    max_attempts: int = 4
    """Orders tried on the geometric bounds before the subgoal fails."""

    path_restarts: int = 1
    """When no path is found for an order's P_seq solution, P_seq solved this many times more
    from a sampled mobile base (another handover and approach, §IV-E's restarts one level up)
    and the paths tried again, before the next order."""

    way_in: WayInConfig = field(default_factory=WayInConfig)
    """The look-ahead that defers an order which would shut a nearby part in
    (:mod:`planner.bounds.wayin`)."""
