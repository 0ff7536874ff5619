"""Temporary support: which parts must be held or shored for a state to stand, and where.

When no candidate keeps the structure standing (a dry vault before its keystone is the classic
case, paper §VI and the falsework of real vaults), the planner continues with a "needs support"
flag instead of failing. The support LP (model.solve_lp, mode ``support``) forbids tension and
lets external forces act on every free part at its support points (its centre of mass and its
extreme vertices along ±x, ±y, ±z, where a prop, a strut or a gripper can act), minimising the
weighted L1 size of those forces. A sparse set of parts comes from:

1. the L1 LP, then ``support_reweight_iterations`` rounds of reweighted L1 (Candès, Wakin and
   Boyd 2008: weights 1/(|s_i| + ε) push small supports to zero);
2. greedy pruning: each supported part, smallest support first, is priced out of reach
   (cost ``PRUNED_PENALTY``) and left out when the LP still gives it no support, i.e. the
   others can hold the state without it.

The result is irreducible: no single part of it can be left out (pruning only ever shrinks the
set, and a part that was needed by a larger set is needed by a smaller one). It is not proven
to be of minimum cardinality (that would be a MILP).
"""

from __future__ import annotations

import time
from collections.abc import Collection, Sequence
from typing import TYPE_CHECKING, Literal

import numpy as np

from planner.deadline import Deadline
from planner.stability.equilibrium import Array
from planner.stability.results import SupportPoint, SupportResult
from planner.stability.solution import StateSolution

if TYPE_CHECKING:
    from planner.stability.model import State, StaticsModel

#: A support force pointing down by more than this share of its size comes from above: no
#: prop gives that (it would need a counterweight or a clamp).
SHORE_DOWNWARD_SHARE = 0.1

#: Cost per unit support on a part being pruned, relative to 1 on the parts kept: high enough
#: that the LP uses it only when the others cannot hold the state.
PRUNED_PENALTY = 1e4


def support_points(model: StaticsModel, forces: Array, tol: float) -> tuple[SupportPoint, ...]:
    """The support forces (P, 3) in scaled units above ``tol`` as points on their parts.

    A force that pushes into the part from below or from the side is a ``shore`` (a prop, a
    strut or falsework can give it); a pull or a push from above is a ``hold`` (a robot or a
    clamp must grip the part).
    """
    geom = model.geom
    out = []
    for k in np.flatnonzero(np.abs(forces).sum(axis=1) > tol):
        i = int(geom.support_owner[k])
        p = geom.support_point[k]
        F = forces[k] * model.force_unit
        inward = float(F @ (geom.com[i] - p)) >= 0.0
        from_above = F[2] < -SHORE_DOWNWARD_SHARE * float(np.linalg.norm(F))
        kind: Literal["shore", "hold"] = "shore" if inward and not from_above else "hold"
        out.append(SupportPoint(geom.ids[i], p.copy(), F, kind))
    return tuple(out)


def _weight(model: StaticsModel, st: State) -> float:
    return max(float(model.geom.mass[st.free].sum() / model.geom.mass_scale), 1e-12)


def needed_support(
    model: StaticsModel,
    placed: Collection[str],
    candidates: Sequence[str],
    deadline: Deadline | None,
    held: Collection[str] = (),
) -> SupportResult:
    """See :meth:`planner.stability.StaticsModel.needed_support`."""
    t0 = time.perf_counter()
    cfg = model.config
    held = tuple(sorted(set(held)))
    verdict = model.evaluate(placed, candidates, held=held, deadline=deadline)
    if verdict.status == "stable":
        return SupportResult(False, "stable", reason=verdict.reason, seconds=verdict.seconds)
    if verdict.status == "floating":
        index = model.design.index
        lifts = []
        for p in verdict.floating:
            i = index[p]
            lift = np.array([0.0, 0.0, model.geom.mass[i] * cfg.gravity])  # carry its weight
            lifts.append(SupportPoint(p, model.geom.com[i].copy(), lift, "hold"))
        return SupportResult(
            True, "floating", tuple(lifts), verdict.floating, True, 0,
            time.perf_counter() - t0, "parts touch nothing: they must be held",
        )  # fmt: skip
    if verdict.status != "unstable":
        status: Literal["timeout", "error"] = "timeout" if verdict.status == "timeout" else "error"
        return SupportResult(True, status, reason=verdict.reason)
    st = model.state(set(placed) | set(candidates), held)
    if verdict.measure == "torque" and not cfg.plastic_redistribution:
        return _elastic_support(model, placed, candidates, verdict.failing, deadline, t0, held)
    tol = cfg.support_tolerance * _weight(model, st)
    n = model.geom.n_elements
    solves = 0

    def solve(weights: Array) -> StateSolution:
        nonlocal solves
        solves += 1
        return model.solve_lp(st, "support", model.time_left(deadline), weights)

    sol = solve(np.ones(n))
    if sol.status != "optimal":
        return SupportResult(True, "timeout" if sol.status == "timeout" else "error",
                             lp_solves=solves, reason=f"support LP: {sol.status}")  # fmt: skip
    eps = max(float(sol.support_size.max()) * 1e-2, tol)
    for _ in range(cfg.support_reweight_iterations):
        nxt = solve(1.0 / (sol.support_size + eps))
        if nxt.status != "optimal":
            break
        sol = nxt
    allowed = sol.support_size > tol
    minimal = True
    # Pruning by penalty, not by forbidding: the LP stays feasible (an interior-point solver
    # cannot prove infeasibility quickly) and a part is left out when, priced out of reach,
    # it still gets (almost) no support.
    for i in np.argsort(sol.support_size):
        if not allowed[i]:
            continue
        if model.time_left(deadline) <= 0:
            minimal = False
            break
        trial = allowed.copy()
        trial[i] = False
        nxt = solve(np.where(trial, 1.0, PRUNED_PENALTY))
        if nxt.status == "optimal" and nxt.support_size[~trial].max() <= tol:
            allowed, sol = trial, nxt
    size = np.where(allowed, sol.support_size, 0.0)
    parts = tuple(model.geom.ids[i] for i in np.argsort(-size) if size[i] > tol)
    keep = allowed[model.geom.support_owner]
    supports = support_points(model, np.where(keep[:, None], sol.support, 0.0), tol / 10)
    return SupportResult(
        True, "supported", supports, parts, minimal, solves, time.perf_counter() - t0,
        f"{len(parts)} part(s) must be held or shored: " + ", ".join(parts[:8]),
    )  # fmt: skip


def _elastic_support(
    model: StaticsModel,
    placed: Collection[str],
    candidates: Sequence[str],
    failing: tuple[str, ...],
    deadline: Deadline | None,
    t0: float,
    already: tuple[str, ...] = (),
) -> SupportResult:
    """Support for connected states judged elastically (brittle joints).

    An LP would only show that *some* equilibrium within capacity exists with the supports; the
    verdict, though, is the elastic distribution's. So the set grows by the free ends of the
    joints still overloaded when the current set is held fixed, until the state stands, and is
    then pruned greedily against the same elastic check. Each check is one factorisation.
    Parts ``already`` held stay fixed throughout and are neither pruned nor reported.
    """
    held: list[str] = []
    solves = 0
    result = None
    while failing:
        if model.time_left(deadline) <= 0:
            return SupportResult(True, "timeout", lp_solves=solves, reason="deadline passed")
        new = [p for p in failing if p not in held and p not in already]
        if not new:  # the overloaded joints' free ends are all held: holding more cannot help
            return SupportResult(
                True, "error", lp_solves=solves,
                reason="joints overloaded between parts that are already held",
            )  # fmt: skip
        held += new
        result = model.evaluate(placed, candidates, held=[*already, *held], deadline=deadline)
        solves += 1
        if result.status not in ("stable", "unstable"):
            return SupportResult(True, "error", lp_solves=solves, reason=result.reason)
        failing = result.failing
    minimal = True
    index = model.design.index
    mass = model.geom.mass
    for p in sorted(held, key=lambda q: mass[index[q]]):  # light parts first: cheapest to hold
        if model.time_left(deadline) <= 0:
            minimal = False
            break
        trial = [q for q in held if q != p]
        solves += 1
        if model.evaluate(placed, candidates, held=[*already, *trial], deadline=deadline).stable:
            held = trial
    st = model.state(set(placed) | set(candidates), [*already, *held])
    sol = model.elastic_solve(st)
    reactions = model.reactions(st, sol) if sol is not None else {}
    supports = tuple(
        _wrench_point(model, p, reactions[p]) for p in held if p in reactions
    )  # fmt: skip
    order = sorted(held, key=lambda q: -float(np.linalg.norm(reactions.get(q, np.zeros(6))[:3])))
    return SupportResult(
        True, "supported", supports, tuple(order), minimal, solves, time.perf_counter() - t0,
        f"{len(held)} part(s) must be held or shored: " + ", ".join(order[:8]),
    )  # fmt: skip


def _wrench_point(model: StaticsModel, part: str, wrench: Array) -> SupportPoint:
    """A held part's reaction (force, moment about its COM; N, N·m) as a force at a point.

    The point is the foot of the perpendicular from the centre of mass c to the wrench's
    central axis, p = c + F × M / |F|², which leaves only the torsion along F; it is a shore
    when the force pushes up and the axis passes within the part, else a hold.
    """
    i = model.design.index[part]
    c = model.geom.com[i]
    F, M = wrench[:3], wrench[3:]
    f2 = float(F @ F)
    p = c + np.cross(F, M) / f2 if f2 > 1e-12 else c.copy()
    torsion = M - np.cross(p - c, F)
    e = model.design.elements[i]
    size = float(np.linalg.norm(e.aabb_world[1] - e.aabb_world[0]))
    shore = f2 > 1e-12 and F[2] > 0 and float(np.linalg.norm(p - c)) <= size / 2
    return SupportPoint(part, p, F, "shore" if shore else "hold", torsion)
