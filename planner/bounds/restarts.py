"""Stochastic restarts under a time budget (paper §IV-E, §V-D.4), shared by P_pose and P_seq.

The first attempt is warm-started from the previous subgoal. Each further attempt samples the
mobile robot's base translation uniformly around the target — in the ring of distances its
tool reaches from its base (:func:`tool_ring`), away from placed elements, or in the paper's
square — and derives the rest (the crane is not randomised). A bound that has no solution
after ``t_max`` seconds is infeasible; one stopped by the caller's deadline or cancel token
first is a timeout.

Before any NLP, necessary conditions give crisp answers that name the element: a target out
of every robot's reach, a target that overlaps a placed element, a start that collides.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import replace
from functools import partial

import numpy as np
from numpy.typing import NDArray

from planner.bounds.base import BoundFailure, BoundResult, BoundStatus
from planner.bounds.detour import travel_extent
from planner.config import PlannerConfig, RestartConfig
from planner.deadline import Deadline
from planner.design import Site
from planner.logic import ELEMENT_ACTIONS
from planner.nlp.construction import BoundKind
from planner.nlp.guess import base_centre, base_joints
from planner.nlp.instance import stock_pose
from planner.nlp.solve import AttemptReport, ConstructionAttempt, ConstructionTask
from planner.problem import BoundProblem
from planner.robots.fleet import Robot
from planner.scene import State

Array = NDArray[np.float64]
log = logging.getLogger(__name__)

_NAMES = {"pose": "P_pose", "seq": "P_seq"}


def construction_bound(
    problem: BoundProblem,
    kind: BoundKind,
    config: PlannerConfig,
    restarts: RestartConfig,
    deadline: Deadline,
) -> BoundResult:
    """P_pose or P_seq of a problem, with prechecks and restarts."""
    t0, c0 = time.perf_counter(), time.process_time()
    bound = _NAMES[kind]

    def result(status: BoundStatus, reason: str, **kw: object) -> BoundResult:
        return BoundResult(
            kind,
            status,
            reason,
            wall_time=time.perf_counter() - t0,
            cpu_time=time.process_time() - c0,
            **kw,  # type: ignore[arg-type]
        )

    if deadline.expired():
        return result(BoundStatus.TIMEOUT, f"{bound}: the deadline passed before it started")
    pre = precheck(problem, bound)
    if pre is not None:
        return result(BoundStatus.INFEASIBLE, pre[0], failure=pre[1])
    task = ConstructionTask(
        kind,
        problem.skeleton.elements,
        problem.placed,
        problem.start,
        problem.place_hint,
    )
    attempt = ConstructionAttempt(problem.workspace, task, config)
    targets = [problem.design.element(e).com_world[:2] for e in problem.skeleton.elements]
    rng = np.random.default_rng(restarts.seed)
    sampler = BaseSampler(problem, restarts, targets[-1])
    # t_max is a computational budget (§IV-E): seconds of this process's CPU, so a bound
    # answers the same on a busy machine; the caller's deadline is wall-clock time.
    budget_end = time.process_time() + restarts.t_max
    last: AttemptReport | None = None
    n = 0
    iterations = 0
    while n < restarts.max_attempts:
        if deadline.expired():
            return _failed(
                result, bound, problem, BoundStatus.TIMEOUT, "the deadline passed", n, last
            )
        if time.process_time() >= budget_end:
            break
        sampled = n > 0 or restarts.sample_first
        sample = sampler.draw(rng) if sampled else None
        stop: Callable[[], bool] = lambda: deadline.expired() or time.process_time() >= budget_end  # noqa: E731
        report = attempt.run(sample, stop)
        n += 1
        iterations += report.iterations
        if report.ok and report.q is not None and sampler.leaves_stock_blocked(report.q):
            # Not a solution for the next subgoal, whose pick the chassis would stand in: reject
            # it and restart from a sampled base, which the sampler draws off the stock area.
            report = replace(
                report,
                ok=False,
                reason="the mobile robot would be left standing where the next element is "
                "delivered at the stock",
            )
        if report.ok:
            return result(
                BoundStatus.FEASIBLE,
                "",
                configurations=report.q,
                waypoints=_labels(kind, problem),
                element_poses=report.element_poses,
                grasps=report.grasps,
                slung=report.slung,
                cost=report.cost,
                restarts=n - 1,
                attempts=n,
                iterations=iterations,
            )
        last = report
        log.debug("%s attempt %d for %s: %s", bound, n, problem.skeleton.elements, report.reason)
    if deadline.expired():
        return _failed(
            result, bound, problem, BoundStatus.TIMEOUT, "the deadline passed", n, last, iterations
        )
    why = f"t_max = {restarts.t_max:g} s" if n < restarts.max_attempts else f"{n} attempts"
    return _failed(
        result, bound, problem, BoundStatus.INFEASIBLE, f"no solution within {why}", n, last
    )


def tool_ring(robot: Robot, samples: int = 2000, seed: int = 0) -> tuple[float, float]:
    """(r_min, r_max): the horizontal distances (m) from a mobile robot's base to its tool
    over its joint limits — the 5th percentile and the largest of ``samples`` uniformly drawn
    configurations (below r_min the arm must fold back over the chassis; r_max is within a few
    millimetres of the true extreme, which is all a sample region needs).
    """
    ix, iy = base_joints(robot)
    rng = np.random.default_rng(seed)
    Q = rng.uniform(robot.lower, robot.upper, size=(samples, robot.n_dof))
    Q[:, [ix, iy]] = 0.0
    P = np.stack([robot.tool_pose(q)[:2, 3] for q in Q])
    centre = base_centre(robot, Q[0])  # the same for every row: x = y = 0
    r = np.linalg.norm(P - centre, axis=1)
    return float(np.percentile(r, 5)), float(r.max())


def chassis_radius(robot: Robot, below: float) -> float:
    """The farthest (m) from a mobile robot's base axis that a shape reaching lower than
    ``below`` above its base comes, at its home configuration (the boxes around the shapes;
    the chassis, not the arm held above it)."""
    floor = float(robot.kinematics.body_poses(robot.home)[max(base_joints(robot)) + 1][2, 3])
    return travel_extent(robot, robot.home, floor + below)[1]


def _stock_box(site: Site, ground_z: float) -> Array:
    """(2, 3) the stock area's floor box, lo and hi (its top at the ground: it blocks)."""
    cx, cy, _ = site.stock_center
    sx, sy = site.stock_size
    return np.array([[cx - sx / 2, cy - sy / 2, ground_z], [cx + sx / 2, cy + sy / 2, ground_z]])


def _stock_footprint(problem: BoundProblem, element_id: str) -> Array:
    """(2, 2) lo, hi: the floor box an element covers when it is delivered at the stock."""
    T = stock_pose(problem.design, problem.scene, element_id)
    V = problem.scene.hulls[element_id].vertices @ T[:3, :3].T + T[:3, 3]
    return np.stack([V[:, :2].min(axis=0), V[:, :2].max(axis=0)])


class BaseSampler:
    """The restart samples of the mobile robot's base translation for one bound call.

    ``ring``: uniform over the annulus around the target's centre of mass at the distances of
    :func:`tool_ring` (uniform in area, not in radius); a position whose chassis disc (radius
    ``base_radius``, or :func:`chassis_radius`) meets the floor box of a placed element
    standing lower than the chassis top, or a keep-out zone, is drawn again (up to 50 times:
    then the last is kept).
    ``square``: uniform in the square of half width ``sample_half_width`` (§V-D.4).
    """

    #: Height (m) above the ground below which a placed element's box blocks the chassis.
    CHASSIS_TOP = 0.6

    def __init__(self, problem: BoundProblem, restarts: RestartConfig, target: Array) -> None:
        self.target = np.asarray(target, dtype=float)
        self.config = restarts
        self.problem = problem
        self._blocked: Array | None = None  # (k, 2, 2) floor boxes lo, hi; on the first draw

    @property
    def radius(self) -> float:
        """The chassis disc's radius (m)."""
        if self.config.base_radius is not None:
            return self.config.base_radius
        mobile = self.problem.fleet.mobile
        return self.problem.workspace.memo(
            (chassis_radius, mobile.name, self.CHASSIS_TOP),
            lambda: chassis_radius(mobile, self.CHASSIS_TOP),
        )

    @property
    def blocked(self) -> Array:
        """(k, 2, 2) floor boxes of the placed elements, the keep-out zones that stand lower
        than the chassis top, and the stock area (most bound calls draw no sample: built on
        the first).

        The stock area is where the next element is delivered and where the crane's next
        pick starts, while the mobile robot waits where this subgoal leaves it: a base left
        there stands in that element's way, and no restart of the next subgoal can move it.
        """
        if self._blocked is None:
            scene = self.problem.scene
            boxes = [scene.element_box(e) for e in sorted(self.problem.placed)]
            boxes += list(scene.keep_out_boxes.values())
            boxes.append(_stock_box(self.problem.design.site, scene.ground_z))
            B = np.stack(boxes) if boxes else np.zeros((0, 2, 3))
            self._blocked = B[B[:, 0, 2] < scene.ground_z + self.CHASSIS_TOP][:, :, :2]
        return self._blocked

    def draw(self, rng: np.random.Generator) -> Array:
        """One sample (2,)."""
        if self.config.sample_region == "square":
            return self.target + rng.uniform(-1, 1, 2) * self.config.sample_half_width
        mobile = self.problem.fleet.mobile
        r0, r1 = self.problem.workspace.memo((tool_ring, mobile.name), lambda: tool_ring(mobile))
        xy = self.target
        for _ in range(50):
            r = math.sqrt(rng.uniform(r0 * r0, r1 * r1))
            phi = rng.uniform(0.0, 2.0 * math.pi)
            xy = self.target + r * np.array([math.cos(phi), math.sin(phi)])
            if not self._covered(xy):
                break
        return xy

    def leaves_stock_blocked(self, q: Mapping[str, Array]) -> bool:
        """Does a solution (agent → (T + 1, n_dof)) leave the mobile robot's chassis over the
        footprint of an element still to be delivered at the stock, at its last waypoint?"""
        mobile = self.problem.fleet.mobile
        xy = base_centre(mobile, np.asarray(q[mobile.name])[-1])
        later = set(self.problem.design.index) - self.problem.placed
        later -= set(self.problem.skeleton.elements)
        ws, problem = self.problem.workspace, self.problem
        for eid in sorted(later):
            lo, hi = ws.memo((_stock_footprint, eid), partial(_stock_footprint, problem, eid))
            gap = np.maximum(0.0, np.maximum(lo - xy, xy - hi))
            if np.hypot(gap[0], gap[1]) < self.radius:
                return True
        return False

    def _covered(self, xy: Array) -> bool:
        if not len(self.blocked):
            return False
        gap = np.maximum(0.0, np.maximum(self.blocked[:, 0] - xy, xy - self.blocked[:, 1]))
        return bool(np.any(np.hypot(gap[:, 0], gap[:, 1]) < self.radius))


def _failed(
    result: Callable[..., BoundResult],
    bound: str,
    problem: BoundProblem,
    status: BoundStatus,
    words: str,
    n: int,
    last: AttemptReport | None,
    iterations: int = 0,
) -> BoundResult:
    elements = ", ".join(repr(e) for e in problem.skeleton.elements)
    reason = f"{bound}: placing element {elements}: {words} ({n} attempts)"
    failure = None
    if last is not None:
        reason += f"; last attempt: {last.reason}"
        conf = None
        if last.q is not None and last.waypoint is not None:
            conf = {k: v[last.waypoint].copy() for k, v in last.q.items()}
        failure = BoundFailure(
            element=last.element or problem.skeleton.elements[-1],
            action=last.action,
            waypoint=last.waypoint,
            configuration=conf,
            collisions=last.collisions,
            limit_violations=last.limit_violations,
            nlp_status=last.nlp_status,
            violation=last.violation,
            constraint=last.worst,
        )
    return result(
        status,
        reason,
        restarts=max(0, n - 1),
        attempts=n,
        iterations=iterations,
        failure=failure or BoundFailure(element=problem.skeleton.elements[-1]),
    )


def _labels(kind: BoundKind, problem: BoundProblem) -> tuple[str, ...]:
    if kind == "pose":
        return (f"final: place {problem.skeleton.elements[-1]}",)
    return tuple(f"{a} {e}" for e in problem.skeleton.elements for a in ELEMENT_ACTIONS)


def precheck(problem: BoundProblem, bound: str) -> tuple[str, BoundFailure] | None:
    """Necessary conditions before any NLP: reach, free targets, a valid start.

    Returns (reason, failure data) when one fails, None when all hold.
    """
    ws = problem.workspace
    unreachable = ws.unreachable()
    for eid in problem.skeleton.elements:
        if eid in unreachable:
            return f"{bound}: {unreachable[eid]}", BoundFailure(element=eid)
    scene = problem.scene
    scene.sync(problem.placed)
    earlier: list[str] = []
    try:
        for eid in problem.skeleton.elements:
            v = scene.element_check(eid, problem.design.element(eid).T_world_element)
            if not v.valid:
                return (
                    f"{bound}: the target of element {eid!r} is occupied: {v.reason}",
                    BoundFailure(element=eid, collisions=v.collisions),
                )
            scene.add_placed([eid])
            earlier.append(eid)
    finally:
        scene.remove_placed(earlier)
    v = scene.check(State(problem.start))
    if not v.valid:
        eid = problem.skeleton.elements[0]
        return (
            f"{bound}: the start configuration before element {eid!r} is invalid: {v.reason}",
            BoundFailure(
                element=eid,
                configuration=dict(problem.start),
                collisions=v.collisions,
                limit_violations=v.limit_violations,
            ),
        )
    return None
