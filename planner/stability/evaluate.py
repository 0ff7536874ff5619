"""One evaluation of the stability bound P_stab on U ∪ W (paper §IV-C, §V-D.3).

Order of the tests, cheapest first: the no-contact test (a candidate, or a group of parts, that
touches nothing holding it is rejected before any solver runs); then the equilibrium: the dry
RBE LP when any active contact is dry (ψ = tension ratio), else the elastic solve of the
connected joints (ψ = Σ |joint moment| / |U ∪ W|; an LP only with plastic redistribution, or
when the joints leave a part free). An unstable state names its failing parts: for dry states
those the least-support LP has to hold, for connected ones the free ends of overloaded joints.
"""

from __future__ import annotations

import math
import time
from collections.abc import Collection, Sequence
from typing import TYPE_CHECKING

import numpy as np

from planner.deadline import Deadline
from planner.stability.lp import LPStatus
from planner.stability.neighbors import floating_candidates
from planner.stability.results import StabilityResult, Status
from planner.stability.solution import StateSolution

if TYPE_CHECKING:
    from planner.stability.model import State, StaticsModel


def _weight(model: StaticsModel, st: State) -> float:
    """Weight of the free parts in scaled units (≥ a tiny floor so ratios stay finite)."""
    return max(float(model.geom.mass[st.free].sum() / model.geom.mass_scale), 1e-12)


def _torque(model: StaticsModel, st: State, sol: StateSolution) -> tuple[float, float]:
    """(Σ |joint moment| in N·m, largest utilisation) over the state's active joints."""
    active = st.active[model.connected_contacts]
    w = sol.connected.reshape(-1, 6)[active]
    if not len(w):
        return 0.0, 0.0
    torque = float(np.linalg.norm(w[:, 3:], axis=1).sum() * model.moment_unit)
    return torque, float(model.connected_utilisation(w).max())


def failing_parts(
    model: StaticsModel, st: State, deadline: Deadline | None
) -> tuple[tuple[str, ...], StateSolution]:
    """Parts that need an external wrench in the least-support equilibrium (no tension)."""
    sol = model.solve_lp(st, "locate", model.time_left(deadline))
    if sol.status != "optimal":
        return (), sol
    tol = model.config.support_tolerance * _weight(model, st)
    need = sol.support_size > tol
    return tuple(model.geom.ids[i] for i in np.flatnonzero(need)), sol


def _unsolved(
    st: State, status: LPStatus, t0: float, why: str, solver: str, iterations: int
) -> StabilityResult:
    """The result of a state whose solve did not finish (time limit, or a solver failure)."""
    kind: Status = "timeout" if status == "timeout" else "error"
    return StabilityResult(
        kind, math.inf, "none", False, st.parts, reason=why, solver=solver,
        iterations=iterations, seconds=time.perf_counter() - t0,
    )  # fmt: skip


def evaluate_state(
    model: StaticsModel,
    placed: Collection[str],
    candidates: Sequence[str],
    held: Collection[str],
    deadline: Deadline | None,
) -> StabilityResult:
    """See :meth:`planner.stability.StaticsModel.evaluate`."""
    t0 = time.perf_counter()
    cfg = model.config
    cands = tuple(candidates)
    parts = set(placed) | set(cands)
    st = model.state(parts, held)
    held_set = set(held)
    lonely = {w for w in floating_candidates(model.design, placed, cands) if w not in held_set}
    floating = tuple(sorted(lonely | set(model.floating_groups(st))))
    if floating:
        return StabilityResult(
            "floating", math.inf, "none", False, st.parts, failing=floating, floating=floating,
            reason=f"{len(floating)} part(s) touch no support, ground or placed part: "
            + ", ".join(floating[:5]), seconds=time.perf_counter() - t0,
        )  # fmt: skip
    if not st.free.any():
        return StabilityResult(
            "stable", 0.0, "none", cfg.psi_threshold >= 0, st.parts,
            reason="every part is fixed", seconds=time.perf_counter() - t0,
        )  # fmt: skip
    if model.time_left(deadline) <= 0:
        return _unsolved(st, "timeout", t0, "deadline passed before solving", "none", 0)
    dry = st.active & ~model.connected
    if dry.any():
        return _dry(model, st, deadline, t0)
    return _connected(model, st, deadline, t0)


def _dry(model: StaticsModel, st: State, deadline: Deadline | None, t0: float) -> StabilityResult:
    cfg = model.config
    sol = model.solve_lp(st, "psi", model.time_left(deadline))
    if sol.status != "optimal":
        why = f"RBE LP: {sol.status}"
        return _unsolved(st, sol.status, t0, why, cfg.lp_solver, sol.iterations)
    weight = _weight(model, st)
    tension = float(sol.tension.sum())
    residual = float(sol.support_size.sum())
    ratio = (tension + residual) / weight
    torque, util = _torque(model, st, sol)
    stable = ratio <= cfg.tension_tolerance
    failing: tuple[str, ...] = ()
    iterations = sol.iterations
    if stable:
        reason = f"stands in compression and friction (μ = {model.mu:g})"
    else:
        if cfg.locate_failures:
            failing, located = failing_parts(model, st, deadline)
            iterations += located.iterations
        reason = (
            f"needs tension {ratio:.3g} × the free parts' weight"
            + (f" (and {residual / weight:.3g} × in external force)" if residual > 1e-9 else "")
            + (f"; fails: {', '.join(failing[:8])}" if failing else "")
        )
    psi = ratio
    return StabilityResult(
        "stable" if stable else "unstable", psi, "tension",
        stable and psi <= cfg.psi_threshold, st.parts, failing=failing, tension_ratio=ratio,
        torque_per_part=torque / len(st.parts), max_utilisation=util, reason=reason,
        solver=cfg.lp_solver, iterations=iterations, seconds=time.perf_counter() - t0,
        force_builder=model.force_builder(st, sol),
    )  # fmt: skip


def _connected(
    model: StaticsModel, st: State, deadline: Deadline | None, t0: float
) -> StabilityResult:
    cfg = model.config
    elastic = model.elastic_solve(st)
    solver, iterations = "kkt", 0
    failing: tuple[str, ...] = ()
    overloaded: tuple[tuple[str, str], ...] = ()
    if elastic is not None:
        sol = elastic
        torque, util = _torque(model, st, sol)
        overloaded = model.overloaded(st, sol)
        stable = not overloaded
        # The joints that break name the failing parts: no LP needed (brittle joints).
        failing = model.free_ends(st, overloaded)
        names = ", ".join(f"{a}–{b}" for a, b in overloaded[:4])
        reason = (
            f"elastic joints within capacity (largest use {100 * util:.0f} %)"
            if stable
            else f"{len(overloaded)} joint(s) over capacity (largest use {100 * util:.0f} %: "
            f"{names})"
        )
    else:  # dependent rows: the joints leave some part free to move in some direction
        stable, util, torque = False, math.inf, math.inf
        reason = "the joints leave a part free to move"
    if elastic is None or (overloaded and cfg.plastic_redistribution):
        # Lower-bound theorem: the state stands if *some* equilibrium stays within capacity.
        located, plastic = failing_parts(model, st, deadline)
        solver, iterations = f"kkt+{cfg.lp_solver}", plastic.iterations
        if plastic.status != "optimal":
            why = f"capacity LP: {plastic.status}"
            return _unsolved(st, plastic.status, t0, why, solver, iterations)
        stable, failing = not located, located
        if elastic is None:  # no elastic distribution: report the LP's equilibrium
            sol = plastic
            torque, util = _torque(model, st, sol)
        if stable:
            reason = f"joints redistribute within capacity (elastic use {100 * util:.0f} %)"
    psi = torque / len(st.parts)
    return StabilityResult(
        "stable" if stable else "unstable", psi, "torque", stable and psi <= cfg.psi_threshold,
        st.parts, failing=failing, overloaded=overloaded, torque_per_part=psi,
        max_utilisation=util, reason=reason, solver=solver, iterations=iterations,
        seconds=time.perf_counter() - t0, force_builder=model.force_builder(st, sol),
    )  # fmt: skip
