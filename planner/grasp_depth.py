"""How deep each robot's tool goes into the part it takes, carries and lets go of, over a plan.

A tool may touch the element it holds; it may not penetrate it (issue 24: a hook hanging a
voussoir by a face tilted 48° from its axis sank 4 cm into it). This measures it on the plan
as exported, independent of the bounds that keep it: for every step, every shape of every
robot against the step's element, at every sampled state of the step — the approach to the
pick, the carry, the handover and the retreat after the release (in the next step too:
the previous step's element at its target) — by the exact signed
distance of coal (:meth:`planner.meshes.ElementMeshes.shape_distance`) on the element's
triangle mesh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.design import Design
from planner.export.timeline import plan_fleet, q_at, robot_tracks
from planner.geometry import pose_to_matrix
from planner.meshes import ElementMeshes, shape_geometry
from planner.plan import Plan, PlanStep
from planner.robots.fleet import Fleet

Array = NDArray[np.float64]

#: Seconds between two states measured: the issue's replay sampled at 0.05 s.
SAMPLE_DT = 0.05


@dataclass(frozen=True)
class StepDepth:
    """The deepest a robot shape goes into the step's element (or the previous step's, at
    its target) over the step.

    Attributes:
        order: the step's place in the sequence.
        element: the id of the element it goes deepest into.
        depth: the deepest penetration (m; 0 when nothing overlaps).
        shape: ``robot/shape`` that goes deepest ("" when nothing overlaps).
        t: when, seconds from the start of the construction.
        states: states measured in the step.
    """

    order: int
    element: str
    depth: float
    shape: str
    t: float
    states: int


def tool_depths(plan: Plan, design: Design) -> list[StepDepth]:
    """Per step, the deepest penetration of a robot shape into the step's element (its own
    part: the one it picks, carries, hands over and places), at states ``SAMPLE_DT`` apart."""
    fleet = plan_fleet(plan, design)
    robots = robot_tracks(plan, fleet, SAMPLE_DT)
    meshes = ElementMeshes(design)
    geoms = {tr.name: shape_geometry(tr.shape) for tr in robots if tr.shape is not None}
    t_all = robots[0].t
    out = []
    start = 0.0
    for k, step in enumerate(plan.steps):
        lo, hi = start - 1e-9, start + step.duration + 1e-9
        idx = np.flatnonzero((t_all >= lo) & (t_all <= hi))
        E = [_element_pose(step, fleet, design, float(x)) for x in t_all[idx] - start]
        start += step.duration
        best = StepDepth(step.order, step.element, 0.0, "", float(t_all[idx[0]]), len(idx))
        # The previous step's element, at its target: the tool that let go of it backs off it.
        before = [] if k == 0 else [(plan.steps[k - 1].element, None)]
        for eid, poses in [(step.element, E), *before]:
            for tr in robots:
                g = geoms[tr.name]
                for n, i in enumerate(idx):
                    T_e = design.element(eid).T_world_element if poses is None else poses[n]
                    d = meshes.shape_distance(g, tr.T_world_body[i], eid, T_e)
                    if -d > best.depth:
                        best = StepDepth(step.order, eid, -d, tr.name, float(t_all[i]), len(idx))
        out.append(best)
    return out


def _element_pose(step: PlanStep, fleet: Fleet, design: Design, t: float) -> Array:
    """(4, 4) the step's element at step time ``t``: at the stock where its first holder
    takes it, in each holder's tool by its grasp while it holds it (the later holder from
    the handover on), at its target after the last release."""
    holdings = sorted(step.holding, key=lambda h: (h.t_start, h.t_end))
    if not holdings:
        return design.element(step.element).T_world_element
    if t >= holdings[-1].t_end - 1e-9:
        return design.element(step.element).T_world_element
    h = next((h for h in reversed(holdings) if h.t_start <= t), holdings[0])
    robot = fleet.robot(h.agent)
    tr = next((tr for tr in step.trajectories if tr.agent == h.agent and tr.t), None)
    q = robot.home if tr is None else q_at(tr, max(t, h.t_start))
    G = pose_to_matrix(h.grasp_position, h.grasp_quaternion_wxyz)
    T: Array = robot.tool_pose(q) @ G
    return T
