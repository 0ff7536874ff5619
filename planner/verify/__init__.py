"""Independent replay of a plan (``montage.plan/1``): a second opinion that shares no code
with the planner's bounds.

It reads the plan file (the pydantic models of :mod:`planner.plan`, which are the format
itself: reading them is reading the file) and the design (elements, meshes, site, contacts:
data); the robots come from the plan's embedded robot file, read by :mod:`.robots` into
pinocchio models of its own. Nothing here imports the planner's geometry, kinematics, contact
rules, sampling, scene, statics or bounds (a test walks the imports).

What it checks, step by step, at states spaced so that no point of any body moves more than
``VerifyConfig.max_step`` between two of them (:mod:`.motion`):

- every robot shape — tools and the crane's rope included — against every element, the one
  being carried included: a tool may touch an element, sinking in no deeper than
  ``grasp_tolerance`` (2 mm); any other shape ``robot_tolerance``; against the ground, the
  keep-out zones and the other shapes (:mod:`.collisions`, exact depths in coal by
  :mod:`.geometry`);
- the carried element against the placed ones (no deeper than at their targets), the ground
  and the keep-out zones;
- joint limits, and velocity and acceleration limits where the robot file declares them
  (:mod:`.limits`; the report notes the joints without);
- grasps by touch, holders that agree at a handover, each element at its target, each step
  starting where the last ended, no element placed twice;
- every partial structure standing with the temporary supports the plan calls for, by an
  equilibrium LP over the design's contacts (:mod:`.statics`);
- given an animated glTF, each element's node within ``export_tolerance`` of the plan
  (:mod:`.export`).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pygltflib
from numpy.typing import NDArray

from planner.design import Design
from planner.plan import Plan, PlanStep
from planner.verify.collisions import World
from planner.verify.export import corner_error, element_tracks, load_gltf
from planner.verify.limits import check_positions, check_rates, runs, undeclared
from planner.verify.motion import StepMotion, Window, angles, quat_matrix
from planner.verify.report import VerifyConfig, VerifyReport, Violation, ViolationKind
from planner.verify.robots import FleetReadError, VFleet, read_fleet
from planner.verify.statics import Equilibrium

__all__ = ["VerifyConfig", "VerifyReport", "Violation", "verify_plan"]

Array = NDArray[np.float64]


class _Step:
    """Collects one step's violations."""

    def __init__(self, index: int, step: PlanStep) -> None:
        self.index, self.step = index, step
        self.violations: list[Violation] = []

    def add(
        self,
        kind: str,
        t: float,
        bodies: tuple[str, ...],
        depth: float,
        detail: str,
        t_end: float | None = None,
    ) -> None:
        k: ViolationKind = kind  # type: ignore[assignment]
        self.violations.append(
            Violation(
                k,
                self.index,
                self.step.element,
                t,
                bodies,
                depth,
                detail,
                t if t_end is None else t_end,
            )
        )


def _grid(
    sr: _Step, fleet: VFleet, previous: Mapping[str, Array], cfg: VerifyConfig
) -> tuple[Array, dict[str, Array]] | None:
    """The step's times (union of the samples and the holding instants) and agent → joint
    values there; joint, velocity and acceleration limits at the samples."""
    given = {tr.agent: tr for tr in sr.step.trajectories}
    for name in given:
        if name not in fleet.names:
            sr.add("plan", 0.0, (name,), 0.0, f"trajectory of unknown agent {name!r}")
    samples: dict[str, tuple[Array, Array]] = {}
    for r in fleet.robots:
        tr = given.get(r.name)
        if tr is None:
            continue
        t, q = np.asarray(tr.t, dtype=float), np.asarray(tr.q, dtype=float)
        if len(t) == 0 or q.shape != (len(t), r.n_dof):
            sr.add(
                "plan",
                0.0,
                (r.name,),
                0.0,
                f"{r.name}'s trajectory has shape {q.shape}, want ({len(t)}, {r.n_dof})",
            )
            return None
        if np.any(np.diff(t) < 0):
            sr.add("plan", 0.0, (r.name,), 0.0, f"{r.name}'s times decrease")
            return None
        check_positions(r, t, q, cfg, sr.add)
        check_rates(r, t, q, cfg, sr.add)
        samples[r.name] = (t, q)
    extra = [x for h in sr.step.holding for x in (h.t_start, h.t_end)]
    t_all = np.unique(np.concatenate([*(t for t, _ in samples.values()), extra, [0.0]]))
    q_all: dict[str, Array] = {}
    for r in fleet.robots:
        if r.name not in samples:
            q_all[r.name] = np.repeat(np.asarray(previous[r.name])[None], len(t_all), axis=0)
            continue
        t, q = samples[r.name]
        q_all[r.name] = np.stack([np.interp(t_all, t, q[:, j]) for j in range(r.n_dof)], axis=1)
    return t_all, q_all


def _windows(step: PlanStep) -> list[Window]:
    out = []
    for h in step.holding:
        G = np.eye(4)
        G[:3, :3] = quat_matrix(h.grasp_quaternion_wxyz)
        G[:3, 3] = h.grasp_position
        out.append(Window(h.agent, float(h.t_start), float(h.t_end), G, h.by))
    return sorted(out, key=lambda w: (w.t0, w.t1))


def _pose_error(Ta: Array, Tb: Array) -> tuple[float, float]:
    return (
        float(np.linalg.norm(Ta[:3, 3] - Tb[:3, 3])),
        float(angles(Ta[None, :3, :3], Tb[None, :3, :3])[0]),
    )


def _grasps(sr: _Step, world: World, motion: StepMotion, ws: list[Window]) -> None:
    """Gaps between holders, touch at each take and release, handovers, the target."""
    cfg, eid = world.config, sr.step.element
    for a, b in itertools.pairwise(ws):
        if b.t0 > a.t1 + 1e-9:
            sr.add(
                "grasp",
                a.t1,
                (f"held:{eid}",),
                b.t0 - a.t1,
                f"{eid!r} is held by nobody from {a.t1:.3f} s to {b.t0:.3f} s",
                b.t0,
            )
    for w in ws:
        if w.agent not in world.fleet.names:
            sr.add("plan", w.t0, (w.agent,), 0.0, f"{w.agent!r} holds {eid!r} but is no robot")
            return
        if w.t1 < w.t0:
            sr.add(
                "plan", w.t0, (w.agent,), 0.0, f"{w.agent}'s holding window ends before it starts"
            )
    r_of = world.fleet.robot
    for w in ws:
        for when in (w.t0, w.t1):
            tcp = r_of(w.agent).tool(motion.joints(np.array([when]))[w.agent])[0]
            gap = world.meshes.point_distance(eid, tcp @ w.G, tcp[:3, 3])
            drop = r_of(w.agent).sling_drop
            if w.by == "sling":
                # The element hangs from the sling, the tool that far above its highest point:
                # nearer, the tool (not the sling's legs) would bear on it.
                if drop is None or gap < drop - cfg.touch_tolerance:
                    sr.add(
                        "grasp",
                        when,
                        (f"{w.agent}/tool", f"held:{eid}"),
                        gap if drop is None else drop - gap,
                        f"{w.agent}'s tool is {gap * 1e3:.1f} mm above {eid!r}, which hangs from "
                        + (
                            "a sling its robot file does not declare"
                            if drop is None
                            else f"its sling {drop * 1e3:.0f} mm below it"
                        ),
                    )
                continue
            if gap > cfg.touch_tolerance:
                sr.add(
                    "grasp",
                    when,
                    (f"{w.agent}/tool", f"held:{eid}"),
                    gap,
                    f"{w.agent}'s tool is {gap * 1e3:.1f} mm from {eid!r}, which it holds by touch",
                )
    for a, b in itertools.pairwise(ws):
        if b.t0 <= a.t1 + 1e-9:
            q = motion.joints(np.array([b.t0]))
            Ta = r_of(a.agent).tool(q[a.agent])[0] @ a.G
            Tb = r_of(b.agent).tool(q[b.agent])[0] @ b.G
            err = max(_pose_error(Ta, Tb))
            if err > cfg.handover_tolerance:
                sr.add(
                    "handover",
                    b.t0,
                    (a.agent, b.agent),
                    err,
                    f"{a.agent} and {b.agent} hold {eid!r} {err * 1e3:.2f} mm / mrad apart",
                )
    target = world.design.element(eid).T_world_element
    err_p, err_r = _pose_error(motion.T_final, target)
    if max(err_p, err_r) > cfg.target_tolerance:
        sr.add(
            "target",
            ws[-1].t1,
            (f"element:{eid}",),
            max(err_p, err_r),
            f"{eid!r} ends {err_p * 1e3:.1f} mm and {err_r * 1e3:.1f} mrad off its target",
        )


def _collisions(
    sr: _Step, world: World, hits: dict[tuple[str, str], dict[int, float]], t: Array
) -> None:
    eid = sr.step.element
    tools = {f"{r.name}/{s}" for r in world.fleet.robots for s in r.tool_shapes}
    for pair, by_state in hits.items():
        ks = np.array(sorted(by_state), dtype=np.int64)
        for run in runs(ks):
            k = int(max(run, key=lambda j: by_state[int(j)]))
            d = by_state[k]
            own = pair[0] in tools and pair[1].split(":", 1)[-1] == eid
            if own:
                word = "holds" if pair[1].startswith("held:") else "takes or lets go of"
                detail = (
                    f"{pair[0]} is {d * 1e3:.1f} mm inside {eid!r}, which it {word} "
                    f"(a tool may sink in {world.config.grasp_tolerance * 1e3:.0f} mm)"
                )
            else:
                detail = f"{pair[0]} hits {pair[1]} ({d * 1e3:.1f} mm deep)"
            sr.add(
                "grasp" if own else "collision",
                float(t[k]),
                pair,
                d,
                detail,
                float(t[int(run[-1])]),
            )


def _stability(sr: _Step, statics: Equilibrium, shored: set[str]) -> None:
    """Does the structure stand once this step's element is in place?"""
    eid = sr.step.element
    for e in sr.step.support_parts:
        if statics.placed[statics.index[e]]:
            statics.hold(e)
    ok, why = statics.add(eid, held=eid in shored)
    if not ok:
        supports = ", ".join(sorted(shored)) or "none"
        sr.add(
            "stability",
            float(sr.step.duration),
            (f"element:{eid}",),
            0.0,
            f"the structure does not stand once {eid!r} is placed, with the temporary "
            f"supports the plan calls for ({supports}): {why}",
        )


def verify_plan(
    plan: Plan,
    design: Design,
    robots: Mapping[str, Any] | None = None,
    config: VerifyConfig | None = None,
    *,
    placed: Sequence[str] = (),
    start: Mapping[str, Array] | None = None,
    gltf: str | Path | pygltflib.GLTF2 | None = None,
) -> VerifyReport:
    """Replay a plan against a design; every violation, none when the plan is sound.

    Args:
        plan: the plan.
        design: the design it was made for.
        robots: a robot file mapping (``montage.robots/1``, numbers resolved); default the
            plan's own (``Plan.robots``).
        config: tolerances.
        placed: elements standing before the first step (a plan that continues another).
        start: agent → (n_dof,) where the agents are then; without it the first step's
            start is not checked for continuity.
        gltf: an animated glTF of the plan (``montage export``) to check against it.
    """
    t0 = time.perf_counter()
    cfg = config or VerifyConfig()
    notes: list[str] = []
    try:
        fleet = read_fleet(robots if robots is not None else plan.robots)
    except (FleetReadError, KeyError, TypeError) as exc:
        v = Violation(
            "plan",
            0,
            plan.steps[0].element if plan.steps else "",
            0.0,
            ("robots",),
            0.0,
            f"the plan's robots cannot be read: {exc}",
            0.0,
        )
        return VerifyReport(False, (v,), len(plan.steps), 0, cfg.max_step, time.perf_counter() - t0)
    notes += undeclared(fleet.robots)
    world = World(design, fleet, cfg)
    statics = Equilibrium(design, cfg.friction)
    for eid in placed:
        world.place(eid)
        statics.add(eid, held=True)  # stood before this plan: not this plan's to check
    known = {e.id for e in design.elements}
    previous = None if start is None else {a: np.asarray(v, float) for a, v in start.items()}
    violations: list[Violation] = []
    fixed: set[str] = set()
    states = 0
    tracks: list[tuple[int, float, Array, Array]] = []
    t_start = 0.0
    for i, step in enumerate(plan.steps):
        sr = _Step(i, step)
        if step.element not in known:
            sr.add(
                "plan", 0.0, (step.element,), 0.0, f"element {step.element!r} is not in the design"
            )
            violations += sr.violations
            continue
        twice = step.element in world.placed
        if twice:
            sr.add(
                "plan",
                0.0,
                (f"element:{step.element}",),
                0.0,
                f"element {step.element!r} is placed twice (again in step {i})",
            )
        grid = _grid(sr, fleet, previous or {r.name: r.home for r in fleet.robots}, cfg)
        if grid is None:
            violations += sr.violations
            continue
        t, q = grid
        if previous is not None:
            for r in fleet.robots:
                jump = float(np.max(np.abs(q[r.name][0] - previous[r.name])))
                if jump > cfg.continuity_tolerance:
                    sr.add(
                        "continuity",
                        0.0,
                        (r.name,),
                        jump,
                        f"{r.name} starts {jump:.4g} (m or rad) from where the previous step ended",
                    )
        ws = _windows(step)
        if not ws:
            sr.add(
                "plan",
                0.0,
                (step.element,),
                0.0,
                f"nobody holds {step.element!r}: it cannot reach its target",
            )
            violations += sr.violations
            continue
        e = design.element(step.element)
        lo, hi = e.vertices.min(axis=0), e.vertices.max(axis=0)
        motion = StepMotion(fleet, t, q, ws, (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2)
        _grasps(sr, world, motion, ws)
        if not any(
            v.kind == "plan" for v in sr.violations if v.bodies != (f"element:{step.element}",)
        ):
            dense = motion.dense(cfg.max_step, [x for w in ws for x in (w.t0, w.t1)])
            states += len(dense.t)
            hits = world.check(dense, step.element)
            _collisions(sr, world, hits, dense.t)
            tracks.append((i, t_start, dense.t, dense.T_element))
        previous = {a: v[-1].copy() for a, v in q.items()}
        if not twice:
            world.place(step.element)
        if not twice:
            fixed |= set(step.support_parts)
            _stability(sr, statics, fixed)
        t_start += float(step.duration)
        violations += sorted(sr.violations, key=lambda v: (v.time, v.kind))
    if gltf is not None:
        violations += _check_export(plan, design, gltf, tracks, cfg)
    else:
        notes.append("no glTF export given: the export was not checked")
    return VerifyReport(
        not violations,
        tuple(violations),
        len(plan.steps),
        states,
        cfg.max_step,
        time.perf_counter() - t0,
        tuple(notes),
        world.exact,
    )


def _check_export(
    plan: Plan,
    design: Design,
    gltf: str | Path | pygltflib.GLTF2,
    tracks: list[tuple[int, float, Array, Array]],
    cfg: VerifyConfig,
) -> list[Violation]:
    """Each element's glTF node against the plan's pose at every replayed state."""
    out = []
    nodes = element_tracks(load_gltf(gltf))
    for i, t_start, t, T_plan in tracks:
        step = plan.steps[i]
        sr = _Step(i, step)
        track = nodes.get(step.element)
        if track is None:
            sr.add(
                "export",
                0.0,
                (f"element:{step.element}",),
                0.0,
                f"the glTF has no node for {step.element!r}",
            )
        else:
            V = design.element(step.element).vertices
            lo, hi = V.min(axis=0), V.max(axis=0)
            corners = np.array(
                [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
            )
            err = corner_error(corners, track.at(t_start + t), T_plan)
            for run in runs(np.flatnonzero(err > cfg.export_tolerance)):
                k = int(run[int(np.argmax(err[run]))])
                sr.add(
                    "export",
                    float(t[k]),
                    (f"gltf:{step.element}", f"element:{step.element}"),
                    float(err[k]),
                    f"the glTF puts {step.element!r} {err[k] * 1e3:.1f} mm from the plan",
                    float(t[int(run[-1])]),
                )
        out += sr.violations
    return out
