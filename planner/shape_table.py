"""The fleet's collision shapes as arrays, for the collision world's box tests (§III-A).

:class:`ShapeTable` holds every robot shape of a fleet with its body and its box in its own
frame, so that the boxes of all shapes — for one state or for the M states of a motion — come
from one batched product with the forward kinematics; it also lists the shape pairs checked
against each other and the shapes checked against the ground. The rules of which pairs are
checked (:func:`allowed`, :func:`shapes_exempt`, :func:`holds_with`) are the robot file's.
:mod:`planner.scene` runs coal's exact queries on the pairs whose boxes meet.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from planner.meshes import CollisionObject
from planner.robots.fleet import GROUND_NAME, Fleet, Robot
from planner.robots.shapes import Shape

Array = NDArray[np.float64]


class ShapeTable:
    """The robots' collision shapes as arrays, for batched bounding boxes and pair tests.

    ``rows`` lists (robot, shape, name, coal object) in fleet order; ``pair_a``/``pair_b`` the
    index pairs of shapes checked against each other (two robots' shapes, or one robot's
    shapes on different bodies that its file does not exempt); ``touches_ground`` the shapes
    checked against the ground.
    """

    def __init__(self, fleet: Fleet, objs: Mapping[tuple[str, str], CollisionObject]) -> None:
        """The table of a fleet whose shapes' coal objects ``objs`` are keyed by (robot name,
        shape name)."""
        self.rows = [
            (r, s, f"{r.name}/{s.name}", objs[(r.name, s.name)])
            for r in fleet.robots
            for s in r.shapes
        ]
        self._robot = [r.name for r, *_ in self.rows]
        self._link = np.array([s.link for _, s, *_ in self.rows], dtype=np.int64)
        self._T = (
            np.stack([s.T_link_shape for _, s, *_ in self.rows])
            if self.rows
            else np.zeros((0, 4, 4))
        )
        boxes = [shape_box(s) for _, s, *_ in self.rows]
        self._box_centre = np.array([(lo + hi) / 2 for lo, hi in boxes]).reshape(-1, 3, 1)
        self._box_half = np.array([(hi - lo) / 2 for lo, hi in boxes]).reshape(-1, 3, 1)
        self.touches_ground = np.array(
            [not allowed(r, s.name, GROUND_NAME) for r, s, *_ in self.rows], dtype=bool
        )
        pairs = [
            (i, j)
            for i, (ra, sa, *_) in enumerate(self.rows)
            for j, (rb, sb, *_) in enumerate(self.rows)
            if i < j and not shapes_exempt(ra, sa, rb, sb)
        ]
        self.pair_a = np.array([i for i, _ in pairs], dtype=np.int64)
        self.pair_b = np.array([j for _, j in pairs], dtype=np.int64)
        self._slices: dict[str, slice] = {}
        start = 0
        for r in fleet.robots:
            self._slices[r.name] = slice(start, start + len(r.shapes))
            start += len(r.shapes)

    def poses(self, bodies: Mapping[str, Array]) -> tuple[Array, Array, Array]:
        """World poses (S, 4, 4) of the shapes and their boxes' corners lo, hi (S, 3)."""
        poses, lo, hi = self.poses_many({name: b[None] for name, b in bodies.items()})
        return poses[0], lo[0], hi[0]

    def poses_many(self, bodies: Mapping[str, Array]) -> tuple[Array, Array, Array]:
        """:meth:`poses` for M states at once: bodies (M, n_bodies, 4, 4) per robot give the
        shapes' poses (M, S, 4, 4) and their boxes' corners lo, hi (M, S, 3).

        The same boxes as :meth:`poses`, from each shape's box centre c and half extents h in
        its own frame: the world box of the turned box is c_w ± |R| h.
        """
        m = len(next(iter(bodies.values())))
        links = np.empty((m, len(self.rows), 4, 4))
        for name, sl in self._slices.items():
            links[:, sl] = bodies[name][:, self._link[sl]]
        poses = links @ self._T
        R = poses[:, :, :3, :3]
        centre = (R @ self._box_centre)[..., 0] + poses[:, :, :3, 3]
        half = (np.abs(R) @ self._box_half)[..., 0]
        return poses, centre - half, centre + half


def shape_box(s: Shape) -> tuple[Array, Array]:
    """Lower and upper corner (3,) of a box around a shape, in the shape's own frame."""
    if s.kind == "box":
        lo, hi = -s.dims / 2, s.dims / 2
    elif s.kind == "sphere":
        lo, hi = -np.full(3, s.dims[0]), np.full(3, s.dims[0])
    elif s.kind == "convex":
        lo, hi = s.points.min(axis=0), s.points.max(axis=0)
    else:  # capsule and cylinder: along the shape's z
        h = np.array([s.dims[0], s.dims[0], s.dims[1] / 2 + s.dims[0]])
        lo, hi = -h, h
    return np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)


def allowed(robot: Robot, a: str, b: str) -> bool:
    """May the robot's shapes (or a shape and ``@ground``) ``a`` and ``b`` touch (its file
    allows the pair)?"""
    return frozenset((a, b)) in robot.allowed


def shapes_exempt(ra: Robot, sa: Shape, rb: Robot, sb: Shape) -> bool:
    """Two robot shapes are not checked against each other: one robot's, on one body or a
    pair its file allows."""
    return ra is rb and (sa.link == sb.link or allowed(ra, sa.name, sb.name))


def holds_with(robot: Robot, shape: Shape, holders: tuple[Robot, ...]) -> bool:
    """The shape is a tool shape of a robot holding the element (it may touch it)."""
    return robot in holders and shape.name in robot.tool_shapes
