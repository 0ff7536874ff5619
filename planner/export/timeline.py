"""Where every body is over a plan's run: robot shapes and elements as sampled world poses.

A plan's steps follow one another: step ``k`` starts when step ``k-1`` ends (the sum of the
step durations before it), and within a step each agent follows its sampled joint trajectory,
linearly between samples (with ``paths`` off the samples are the switching configurations of
P_seq, §IV-A; with paths they are P_full's or the smoothed RRT's waypoints). The joint motion
between samples is sampled again at ``max_dt`` so that revolute joints sweep arcs, not chords.

An element is delivered to the stock area when its step starts (paper §V-C: one at a time),
lies there until the first agent that holds it picks it, rides with the gripper of each holder
in turn — the crane until it lets go at the handover, then the mobile robot — and rests at its
target from the moment the last holder releases it. Its pose in a gripper is the holding's
grasp, ``T_world_element = T_world_tool(q) @ T_tool_element``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from planner.design import Design
from planner.geometry import pose_to_matrix
from planner.plan import Holding, Plan, PlanStep, Trajectory
from planner.robots.fleet import Fleet, Robot, load_fleet, parse_fleet, resolve_fleet
from planner.robots.shapes import Shape

Array = NDArray[np.float64]

#: Longest gap between two samples of a motion, s: short enough that a crane slewing half a
#: turn in a 10 s phase is drawn as an arc, long enough that a 3 h construction stays a few MB.
MAX_SAMPLE_DT = 1.0
#: Samples closer in time than this are one sample (steps meet end to start).
TIME_EPS = 1e-6
#: An element's keyframes are this close (m, at its box's corners) to the plan's motion: a
#: viewer interpolates linearly (slerp for rotations) between them, while the plan moves
#: linearly in joint space — arcs, which keyframes 1 s apart cut by up to 17 mm.
KEYFRAME_TOLERANCE = 2.5e-4
#: Halvings of one interval at most (1 s / 2^12 = 0.24 ms).
MAX_HALVINGS = 12


@dataclass(frozen=True, eq=False)
class BodyTrack:
    """Sampled world poses of one rigid body over the construction.

    Attributes:
        name: unique node name (``element <id>`` or ``<robot>/<shape>``).
        kind: ``element`` or ``robot``.
        t: (n,) seconds from the start of the construction, increasing.
        T_world_body: (n, 4, 4) world pose at each sample; before ``t[0]`` the body is at
            its first pose, after ``t[-1]`` at its last.
        t_appear: before this time the body is not on site (an element not yet delivered).
        element: the element's id (elements only).
        order: the element's place in the sequence (elements only).
        robot: the agent's name (robot shapes only).
        shape: the collision shape drawn (robot shapes only).
    """

    name: str
    kind: Literal["element", "robot"]
    t: Array
    T_world_body: Array
    t_appear: float = 0.0
    element: str | None = None
    order: int | None = None
    robot: str | None = None
    shape: Shape | None = None


def plan_fleet(plan: Plan, design: Design) -> Fleet:
    """The fleet that made the plan: the plan's own robot models when it carries them, else
    the design's default fleet (what the planner used)."""
    if plan.robots:
        return resolve_fleet(parse_fleet(plan.robots, name="plan robots"), design)
    return load_fleet(design)


def step_starts(plan: Plan) -> Array:
    """(n_steps,) start of each step, seconds from the start of the construction."""
    durations = np.array([s.duration for s in plan.steps], dtype=float)
    return np.concatenate([[0.0], np.cumsum(durations)[:-1]]) if len(durations) else durations


def total_duration(plan: Plan) -> float:
    """Length of the whole construction, s: the sum of the step durations."""
    return float(sum(s.duration for s in plan.steps))


def densify(knots: Array, max_dt: float = MAX_SAMPLE_DT) -> Array:
    """Sorted unique ``knots`` with samples added so no gap is longer than ``max_dt``."""
    k = np.unique(np.asarray(knots, dtype=float))
    if len(k) < 2:
        return k
    out = [k[:1]]
    for a, b in itertools.pairwise(k):
        n = max(1, int(np.ceil((b - a) / max_dt - 1e-9)))
        out.append(np.linspace(a, b, n + 1)[1:])
    return _dedupe(np.concatenate(out))


def _dedupe(t: Array) -> Array:
    """Sorted ``t`` without samples within TIME_EPS of the last one kept (so every dropped
    sample has a kept one within TIME_EPS, however many fall close together)."""
    kept: list[float] = []
    for v in np.sort(t):
        if not kept or v - kept[-1] > TIME_EPS:
            kept.append(float(v))
    return np.asarray(kept, dtype=float)


def q_at(trajectory: Trajectory, t: float) -> Array:
    """(n_dof,) joint values of a sampled trajectory at step time ``t`` (clamped to its ends)."""
    ts = np.asarray(trajectory.t, dtype=float)
    q = np.asarray(trajectory.q, dtype=float)
    if len(ts) == 1:
        return q[0].copy()
    return np.array([np.interp(t, ts, q[:, j]) for j in range(q.shape[1])])


def _trajectory(step: PlanStep, agent: str) -> Trajectory | None:
    return next((tr for tr in step.trajectories if tr.agent == agent and tr.t), None)


def _step_knots(step: PlanStep) -> Array:
    knots = [0.0, step.duration]
    for tr in step.trajectories:
        knots.extend(tr.t)
    return np.clip(np.asarray(knots, dtype=float), 0.0, step.duration)


def robot_tracks(plan: Plan, fleet: Fleet, max_dt: float = MAX_SAMPLE_DT) -> list[BodyTrack]:
    """One track per collision shape of every agent over the whole construction.

    All tracks share the sample times: every trajectory sample of every step, densified.
    An agent without a trajectory in a step keeps its last configuration (home before any).
    """
    starts = step_starts(plan)
    times = [
        start + densify(_step_knots(step), max_dt)
        for start, step in zip(starts, plan.steps, strict=True)
    ]
    t = _dedupe(np.concatenate(times)) if times else np.zeros(1)
    tracks = []
    for robot in fleet.robots:
        q = _robot_configurations(plan, robot, starts, t)
        poses = np.stack([robot.shape_poses(qi) for qi in q], axis=1)  # (n_shapes, n, 4, 4)
        for shape, T in zip(robot.shapes, poses, strict=True):
            tracks.append(
                BodyTrack(
                    name=f"{robot.name}/{shape.name}",
                    kind="robot",
                    t=t,
                    T_world_body=T,
                    robot=robot.name,
                    shape=shape,
                )
            )
    return tracks


def _robot_configurations(plan: Plan, robot: Robot, starts: Array, t: Array) -> Array:
    q_last = robot.home.copy()
    # The configuration each step starts from when the agent does not move in it.
    carried = []
    for step in plan.steps:
        carried.append(q_last)
        tr = _trajectory(step, robot.name)
        if tr is not None:
            q_last = np.asarray(tr.q[-1], dtype=float)
    out = np.empty((len(t), robot.n_dof))
    idx = np.clip(np.searchsorted(starts, t + TIME_EPS, side="right") - 1, 0, None)
    for i, (ti, k) in enumerate(zip(t, idx, strict=True)):
        if not plan.steps:
            out[i] = robot.home
            continue
        tr = _trajectory(plan.steps[k], robot.name)
        out[i] = carried[k] if tr is None else q_at(tr, ti - starts[k])
    return out


def _windows(step: PlanStep) -> list[tuple[Holding, float, float]]:
    """Who carries the element when: each holder from when it takes it (or the previous
    holder lets go, whichever is later) until it lets go."""
    out: list[tuple[Holding, float, float]] = []
    end = 0.0
    for h in sorted(step.holding, key=lambda h: (h.t_start, h.t_end)):
        a = max(h.t_start, end)
        if h.t_end > a:
            out.append((h, a, h.t_end))
            end = h.t_end
    return out


def element_tracks(
    plan: Plan, design: Design, fleet: Fleet, max_dt: float = MAX_SAMPLE_DT
) -> list[BodyTrack]:
    """One track per placed element: stock area, each holder's gripper, target."""
    tracks = []
    for start, step in zip(step_starts(plan), plan.steps, strict=True):
        element = design.element(step.element)
        T_target = element.T_world_element
        windows = _windows(step)
        knots = [0.0, step.duration]
        for h, a, b in windows:
            tr = _trajectory(step, h.agent)
            inside = [x for x in (tr.t if tr else []) if a < x < b]
            knots.extend(densify(np.array([a, *inside, b]), max_dt))
        t_local = _dedupe(np.clip(np.asarray(knots), 0.0, max(step.duration, 0.0)))
        T_stock = _carried(step, fleet, windows[0][0], windows[0][1]) if windows else T_target
        release = windows[-1][2] if windows else 0.0

        pose_at = partial(_element_pose, step, fleet, windows, release, T_stock, T_target)
        V = element.vertices
        lo, hi = V.min(axis=0), V.max(axis=0)
        corners = np.array(
            [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        )
        t_local, poses = refine(t_local, pose_at, corners)
        tracks.append(
            BodyTrack(
                name=f"element {step.element}",
                kind="element",
                t=start + t_local,
                T_world_body=poses,
                t_appear=float(start),
                element=step.element,
                order=step.order,
            )
        )
    return tracks


def _element_pose(
    step: PlanStep,
    fleet: Fleet,
    windows: list[tuple[Holding, float, float]],
    release: float,
    T_stock: Array,
    T_target: Array,
    x: float,
) -> Array:
    """The step's element at step time ``x``: at the stock, in a holder's gripper, placed."""
    if x >= release - TIME_EPS:
        return T_target
    if x < windows[0][1]:
        return T_stock
    h = next(h for h, a, b in windows if a - TIME_EPS <= x <= b + TIME_EPS)
    return _carried(step, fleet, h, x)


def _between(Ta: Array, Tb: Array, s: float) -> Array:
    """The pose a glTF viewer shows a fraction ``s`` of the way from Ta to Tb: translation
    linear, rotation by slerp."""
    T = np.eye(4)
    T[:3, 3] = (1 - s) * Ta[:3, 3] + s * Tb[:3, 3]
    turn = Rotation.from_matrix(Ta[:3, :3].T @ Tb[:3, :3]).as_rotvec()
    T[:3, :3] = Ta[:3, :3] @ Rotation.from_rotvec(s * turn).as_matrix()
    return T


def refine(
    t: Array, pose_at: Callable[[float], Array], corners: Array, tol: float = KEYFRAME_TOLERANCE
) -> tuple[Array, Array]:
    """Keyframe times and poses (n, 4, 4) with keyframes added, by halving, wherever the pose a
    viewer interpolates between two of them strays more than ``tol`` (m, at the body's box
    ``corners`` (8, 3)) from the body's true pose at the quarter, half or three-quarter point."""
    times = [float(t[0])]
    poses = [pose_at(float(t[0]))]

    def far(Ta: Array, Tb: Array, a: float, b: float) -> bool:
        for s in (0.25, 0.5, 0.75):
            T_true, T_view = pose_at(a + s * (b - a)), _between(Ta, Tb, s)
            err = (corners @ (T_true[:3, :3] - T_view[:3, :3]).T) + (T_true[:3, 3] - T_view[:3, 3])
            if float(np.linalg.norm(err, axis=1).max()) > tol:
                return True
        return False

    for b in t[1:]:
        todo = [(float(b), pose_at(float(b)), 0)]
        while todo:
            x, Tx, depth = todo[-1]
            a, Ta = times[-1], poses[-1]
            if depth < MAX_HALVINGS and x - a > 2 * TIME_EPS and far(Ta, Tx, a, x):
                m = (a + x) / 2
                todo.append((m, pose_at(m), depth + 1))
                continue
            todo.pop()
            times.append(x)
            poses.append(Tx)
    return np.asarray(times), np.stack(poses)


def _carried(step: PlanStep, fleet: Fleet, holding: Holding, t: float) -> Array:
    """(4, 4) world pose of the step's element in ``holding``'s gripper at step time ``t``."""
    robot = fleet.robot(holding.agent)
    tr = _trajectory(step, holding.agent)
    q = q_at(tr, t) if tr is not None else robot.home
    T_tool_element = pose_to_matrix(holding.grasp_position, holding.grasp_quaternion_wxyz)
    T_world_element: Array = robot.tool_pose(q) @ T_tool_element
    return T_world_element
