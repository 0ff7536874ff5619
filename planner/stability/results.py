"""What the stability bound returns (paper §IV-C, §V-D.3): verdicts, ψ, forces, supports."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

Status = Literal["stable", "unstable", "floating", "timeout", "error"]
Measure = Literal["tension", "torque", "none"]


class UnknownElementError(KeyError):
    """A placed or candidate id that is not an element of the design.

    Attributes:
        elements: the unknown ids.
    """

    def __init__(self, elements: tuple[str, ...]) -> None:
        super().__init__(f"not elements of the design: {', '.join(map(repr, elements))}")
        self.elements = elements


@dataclass(frozen=True, eq=False)
class ContactForce:
    """What one contact transmits in a solved state (forces act on ``b``, their opposite on ``a``).

    Attributes:
        a, b: the contact's element ids (``b`` may be the ground).
        model: ``dry`` (vertex forces in friction cones) or ``connected`` (one joint wrench).
        point: (3,) reference point of the contact (area-weighted centroid), world.
        normal: (3,) unit normal a → b at the reference point.
        force: (3,) resultant force on b, N, world.
        moment: (3,) resultant moment on b about ``point``, N·m, world.
        normal_force: force · normal, N; positive is compression.
        tension: N pulled across the contact (dry: the vertices' tension columns; connected:
            the tensile part of the normal force).
        utilisation: largest share of a connected capacity used (0 for dry contacts).
        vertex_points: (k, 3) the dry force points (empty for connected contacts).
        vertex_forces: (k, 3) the force on b at each of them, N (empty for connected).
    """

    a: str
    b: str
    model: Literal["dry", "connected"]
    point: Array
    normal: Array
    force: Array
    moment: Array
    normal_force: float
    tension: float
    utilisation: float
    vertex_points: Array
    vertex_forces: Array


@dataclass(frozen=True, eq=False)
class StabilityResult:
    """ψ_statics of one partial structure U ∪ W and whether the bound P_stab lets it pass.

    Attributes:
        status: ``stable`` (an admissible equilibrium exists), ``unstable`` (none does),
            ``floating`` (a part touches nothing that holds it: rejected before any solver),
            ``timeout`` (the deadline passed) or ``error`` (the solver failed).
        psi: ψ_statics in the unit of ``measure``: the tension ratio (dry or mixed states) or
            the torque per part in N·m (connected states); inf when floating.
        measure: ``tension``, ``torque`` or ``none`` (nothing was solved).
        admissible: the bound as a necessary condition: stable and ψ ≤ the threshold.
        parts: ids of U ∪ W, sorted.
        failing: parts whose equilibrium fails: those an external force must hold in the
            least-support equilibrium (empty when stable).
        floating: parts in a group with no contact to a support or the ground.
        overloaded: connected joints (a, b) whose elastic wrench exceeds a capacity.
        tension_ratio: minimum tension (plus any residual force) needed / weight of the free parts.
        torque_per_part: Σ joint moment magnitudes / |U ∪ W|, N·m (0 without connected joints).
        max_utilisation: largest capacity share of a connected joint in the reported forces.
        reason: the verdict in words.
        solver: what ran: ``highs`` (LP), ``kkt`` (elastic joints), ``kkt+highs``, ``none``.
        iterations: simplex iterations (0 for ``kkt`` / ``none``).
        seconds: wall time of the evaluation.
    """

    status: Status
    psi: float
    measure: Measure
    admissible: bool
    parts: tuple[str, ...]
    failing: tuple[str, ...] = ()
    floating: tuple[str, ...] = ()
    overloaded: tuple[tuple[str, str], ...] = ()
    tension_ratio: float = 0.0
    torque_per_part: float = 0.0
    max_utilisation: float = 0.0
    reason: str = ""
    solver: str = "none"
    iterations: int = 0
    seconds: float = 0.0
    force_builder: Callable[[], tuple[ContactForce, ...]] | None = field(
        default=None, repr=False, compare=False
    )
    """Builds :attr:`forces` on first access (most bound evaluations never look at them)."""

    @property
    def stable(self) -> bool:
        """True when the structure stands (status ``stable``)."""
        return self.status == "stable"

    @cached_property
    def forces(self) -> tuple[ContactForce, ...]:
        """The force of every active contact of the state (empty when nothing was solved)."""
        return self.force_builder() if self.force_builder is not None else ()


@dataclass(frozen=True, eq=False)
class SupportPoint:
    """One temporary support force: where and how hard a part must be held or shored.

    Attributes:
        part: the element id.
        point: (3,) where the force acts on the part: its centre of mass or one of its extreme
            vertices along ±x, ±y, ±z, world.
        force: (3,) force on the part, N, world.
        kind: ``shore`` (a push into the part from below or the side: a prop, a strut or
            falsework gives it) or ``hold`` (a pull or a push from above: a robot or a clamp
            must grip the part).
        moment: (3,) moment about ``point`` the support must add to the force, N·m (zero for
            the point forces of dry states; the torsion of a held connected part's reaction).
    """

    part: str
    point: Array
    force: Array
    kind: Literal["shore", "hold"]
    moment: Array = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True, eq=False)
class SupportResult:
    """The temporary support a partial structure needs (paper §VI: falsework for vaults).

    Attributes:
        needed: the structure does not stand by itself.
        status: ``stable`` (no support needed), ``supported`` (stands with ``supports``),
            ``floating`` (parts touch nothing: hold them all), ``timeout`` or ``error``.
        supports: the support forces (one or more per part).
        parts: the parts to hold or shore, in order of decreasing support force.
        minimal: no single part of ``parts`` can be left unsupported (an irreducible set,
            found by reweighted L1 and greedy pruning; not proven of minimum cardinality).
        lp_solves: LPs solved to find the set.
        seconds: wall time.
        reason: in words.
    """

    needed: bool
    status: Literal["stable", "supported", "floating", "timeout", "error"]
    supports: tuple[SupportPoint, ...] = ()
    parts: tuple[str, ...] = ()
    minimal: bool = True
    lp_solves: int = 0
    seconds: float = 0.0
    reason: str = ""
