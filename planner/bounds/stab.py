"""P_stab: the stability bound of a candidate placement order (paper §IV-C, §IV-F.1, §V-D.3).

For a candidate sequence W = (w_1, …, w_n) placed onto the standing structure U, the bound
scores Σ_k ψ(U ∪ {w_1 … w_k}) (eq. (6)) with one of the two stability functions of §V-D.3:

- ``neighbors``: ψ_k = −|N(w_k) ∩ (U ∪ {w_1 … w_{k−1}})|, fast and approximate;
- ``statics``: ψ_k = ψ_statics of the partial structure (the tension share a rigid-block
  equilibrium needs for dry joints, the torque per part for connected ones).

A threshold makes it a necessary condition: a sequence in which a part touches nothing that
holds it is infeasible before any solver runs, and with ψ_statics a state that does not stand
is infeasible — unless temporary support is allowed, in which case the sequence stays
feasible, ranked behind every sequence that stands, and each unstable step carries the parts
that must be shored (:func:`shoring`, from :meth:`planner.stability.StaticsModel.needed_support`).
"""

from __future__ import annotations

import time
from collections.abc import Collection
from dataclasses import dataclass

from planner.bounds.base import BoundStatus
from planner.config import StabConfig
from planner.deadline import Deadline
from planner.design import Design
from planner.stability import StaticsModel, floating_candidates, psi_neighbors

#: Rank of a sequence that needs temporary support: behind every sequence that stands.
UNSUPPORTED_PENALTY = 1e6


@dataclass(frozen=True)
class StabProblem:
    """A candidate placement order on a standing structure.

    Attributes:
        design: the design.
        placed: U, the elements standing.
        order: W, the elements the candidate places, in order.
        held: elements shored or held by earlier steps that needed support (fixed).
        model: the statics model of the design (for ``statics``), built once per run.
    """

    design: Design
    placed: frozenset[str]
    order: tuple[str, ...]
    held: frozenset[str] = frozenset()
    model: StaticsModel | None = None


@dataclass(frozen=True)
class StabResult:
    """The verdict of P_stab on one sequence.

    Attributes:
        status: feasible (may proceed to P_pose), infeasible, or timeout.
        score: Σ_k ψ_k, plus :data:`UNSUPPORTED_PENALTY` per step needing support; the
            search ranks by it (lower is better).
        psi: (n,) ψ after each step of the order.
        stable: (n,) whether each partial state stands without new support (None for
            ``neighbors``, which does not decide it).
        support: for each step, the parts that must be held or shored then (filled in by the
            search for the order it keeps, with :func:`shoring`; empty here).
        support_note: for each step needing support, where, in words (likewise).
        reason: why it is infeasible, naming the element.
        seconds: wall time.
    """

    status: BoundStatus
    score: float
    psi: tuple[float, ...]
    stable: tuple[bool | None, ...]
    support: tuple[tuple[str, ...], ...]
    support_note: tuple[str | None, ...]
    reason: str = ""
    seconds: float = 0.0

    @property
    def feasible(self) -> bool:
        """The sequence may go on to P_pose."""
        return self.status is BoundStatus.FEASIBLE

    @property
    def needs_support(self) -> bool:
        """Some step of the sequence does not stand without temporary support."""
        return any(s is False for s in self.stable)


def _infeasible(reason: str, t0: float, n: int) -> StabResult:
    return StabResult(
        BoundStatus.INFEASIBLE,
        float("inf"),
        (float("inf"),) * n,
        (False,) * n,
        ((),) * n,
        (None,) * n,
        reason,
        time.perf_counter() - t0,
    )


def stab_bound(problem: StabProblem, config: StabConfig, deadline: Deadline) -> StabResult:
    """Score and filter one candidate order; never raises for planning failures."""
    t0 = time.perf_counter()
    n = len(problem.order)
    floating = floating_candidates(problem.design, problem.placed | problem.held, problem.order)
    if floating:
        return _infeasible(
            f"element {floating[0]!r} would touch nothing that holds it (no placed neighbour, "
            "not on the ground)",
            t0,
            n,
        )
    psis: list[float] = []
    stable: list[bool | None] = []
    support: list[tuple[str, ...]] = []
    notes: list[str | None] = []
    standing = set(problem.placed)
    score = 0.0

    def timeout() -> StabResult:
        return StabResult(
            BoundStatus.TIMEOUT,
            float("inf"),
            tuple(psis),
            tuple(stable),
            tuple(support),
            tuple(notes),
            "the deadline passed during P_stab",
            time.perf_counter() - t0,
        )

    for w in problem.order:
        if deadline.expired():
            return timeout()
        if config.psi == "neighbors":
            psi = psi_neighbors(problem.design, standing, (w,))
            psis.append(psi)
            standing.add(w)
            support.append(())
            notes.append(None)
            score += psi
            if not config.check_statics or problem.model is None:
                stable.append(None)
                continue
            verdict = problem.model.evaluate(
                standing, (), held=problem.held & standing, deadline=deadline
            )
            if verdict.status == "timeout" and deadline.expired():
                return timeout()
            stable.append(verdict.stable)
            if verdict.stable:
                continue
            if not config.allow_support:
                return _infeasible(
                    f"placing {w!r} leaves a structure that does not stand: {verdict.reason}",
                    t0,
                    n,
                )
            score += UNSUPPORTED_PENALTY
            continue
        model = problem.model or StaticsModel.build(problem.design)
        standing.add(w)
        result = model.evaluate(standing, (), held=problem.held & standing, deadline=deadline)
        if result.status == "timeout" and deadline.expired():
            return timeout()
        psis.append(float(result.psi))
        stable.append(result.stable)
        support.append(())
        notes.append(None)
        if result.stable and result.psi <= config.threshold:
            score += float(result.psi)
            continue
        if not config.allow_support:
            return _infeasible(
                f"placing {w!r} leaves a structure that does not stand: {result.reason}",
                t0,
                n,
            )
        # Ranked behind every order that stands; where to shore is worked out only for the
        # order the search keeps (shoring(), a few LPs), not for every candidate.
        score += UNSUPPORTED_PENALTY + (float(result.psi) if result.psi < float("inf") else 0.0)
    return StabResult(
        BoundStatus.FEASIBLE,
        score,
        tuple(psis),
        tuple(stable),
        tuple(support),
        tuple(notes),
        "",
        time.perf_counter() - t0,
    )


def shoring(
    model: StaticsModel, standing: Collection[str], held: Collection[str], element: str
) -> tuple[tuple[str, ...], str]:
    """The parts to hold or shore so that ``standing`` stands, and where, in words.

    Parts already held stay held; when the support LP names none (or fails), the element
    just placed is held until the structure closes.
    """
    need = model.needed_support(sorted(standing), (), held=sorted(set(held) & set(standing)))
    parts = tuple(p for p in need.parts if p not in held) or (element,)
    by_part: dict[str, list[str]] = {}
    for s in need.supports:
        if s.part in parts:
            force = float((s.force @ s.force) ** 0.5) / 1000
            x, y, z = (round(float(c), 2) for c in s.point)
            by_part.setdefault(s.part, []).append(f"{s.kind} {force:.1f} kN at ({x}, {y}, {z})")
    items = [f"{p}: {'; '.join(v)}" for p, v in by_part.items()] or [
        f"{p}: hold until the structure closes" for p in parts
    ]
    return parts, "temporary support needed — " + ", ".join(items)
