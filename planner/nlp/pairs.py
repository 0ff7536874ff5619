"""Clearance rows between robot capsules: the crane against the mobile robot, and each robot
against itself (paper §III-B, collision avoidance in g_path ≤ 0 of eq. (1)).

One definition for the NLPs that carry them — P_pose and P_seq (:mod:`planner.nlp.construction`,
slots filled by :mod:`planner.nlp.solve`) and P_full's phase NLP (:mod:`planner.bounds.full`):
of two capsules, the shorter one's sampled points (ends and middle) keep their squared distance
from the longer one's axis at least (r₁ + r₂ + margin)². A crane–mobile pair is a slot: one-hot
selectors pick its capsules, so one compiled NLP serves any pairing, and the host writes the
nearest pairs of the current iterate into them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from planner.nlp import features as ft
from planner.nlp.komo import KomoBuilder
from planner.robots.fleet import Robot

if TYPE_CHECKING:  # planner.nlp.construction builds its rows from this module
    from planner.nlp.construction import CapsuleDef

Array = NDArray[np.float64]

#: Where a capsule is sampled along its axis (ends and middle) in the rows.
_SAMPLES = (0.0, 0.5, 1.0)


@dataclass(frozen=True)
class RobotPairSlots:
    """The parameters of ``count`` (crane capsule, mobile capsule) slots of one waypoint.

    Attributes:
        sel_crane: (crane capsules, count) one-hot selector of each slot's crane capsule.
        sel_mobile: (mobile capsules, count) the same for the mobile robot.
        need: (count, 1) the squared clearance each slot keeps (-1: an empty slot).
        flip: (count, 1) 1 where the crane's capsule is the longer one, else 0.
        count: the number of slots.
    """

    sel_crane: Any
    sel_mobile: Any
    need: Any
    flip: Any
    count: int


def robot_pair_slots(
    kb: KomoBuilder, name: str, n_crane: int, n_mobile: int, count: int
) -> RobotPairSlots:
    """The parameters ``{name}/sel_crane``, ``/sel_mobile``, ``/need``, ``/flip`` of ``count``
    slots between robots of ``n_crane`` and ``n_mobile`` capsules."""
    return RobotPairSlots(
        kb.parameter(f"{name}/sel_crane", (n_crane, count)),
        kb.parameter(f"{name}/sel_mobile", (n_mobile, count)),
        kb.parameter(f"{name}/need", (count, 1)),
        kb.parameter(f"{name}/flip", (count, 1)),
        count,
    )


def robot_pair_rows(
    crane_ends: tuple[Any, Any], mobile_ends: tuple[Any, Any], slots: RobotPairSlots
) -> list[Any]:
    """Rows ``d² - need ≥ 0`` of every slot: the shorter capsule's sampled points against the
    longer one's axis, at capsule ends (A, B) (3, m) of each robot."""
    Ac, Bc = crane_ends[0] @ slots.sel_crane, crane_ends[1] @ slots.sel_crane
    Am, Bm = mobile_ends[0] @ slots.sel_mobile, mobile_ends[1] @ slots.sel_mobile
    flip, need = slots.flip, slots.need
    rows = []
    for j in range(slots.count):
        a1, b1, a2, b2 = Ac[:, j], Bc[:, j], Am[:, j], Bm[:, j]
        for u in _SAMPLES:
            p1, p2 = a1 + u * (b1 - a1), a2 + u * (b2 - a2)
            d1 = ft.point_segment_distance_sq(p1, a2, b2)
            d2 = ft.point_segment_distance_sq(p2, a1, b1)
            rows.append((1 - flip[j]) * d1 + flip[j] * d2 - need[j])
    return rows


def nearest_robot_pairs(
    caps_a: Sequence[CapsuleDef],
    ends_a: Array,
    caps_b: Sequence[CapsuleDef],
    ends_b: Array,
    radius: float,
    count: int,
    forced: set[tuple[str, str]],
) -> list[tuple[int, int]]:
    """The ``count`` nearest (crane capsule, mobile capsule) index pairs within ``radius`` (m)
    of each other at capsule ends (m, 2, 3), the pairs of ``forced`` (shape names) first."""
    s = np.linspace(0, 1, 7)
    scored = []
    for i, ca_ in enumerate(caps_a):
        pa = ends_a[i, 0] + s[:, None] * (ends_a[i, 1] - ends_a[i, 0])
        for j, cb in enumerate(caps_b):
            pb = ends_b[j, 0] + s[:, None] * (ends_b[j, 1] - ends_b[j, 0])
            gap = (
                float(np.min(np.linalg.norm(pa[:, None] - pb[None], axis=2)))
                - ca_.radius
                - cb.radius
            )
            if (ca_.shape, cb.shape) in forced:
                scored.append((-math.inf, i, j))
            elif gap <= radius:
                scored.append((gap, i, j))
    scored.sort()
    return [(i, j) for _, i, j in scored[:count]]


def robot_pair_values(
    caps_crane: Sequence[CapsuleDef],
    caps_mobile: Sequence[CapsuleDef],
    pairs: Sequence[tuple[int, int]],
    count: int,
    margin: float,
) -> dict[str, Array]:
    """The values of ``count`` slots (``sel_crane``, ``sel_mobile``, ``need``, ``flip``, see
    :class:`RobotPairSlots`) holding ``pairs``, each kept ``margin`` (m) clear; the rest
    empty."""
    sel_c = np.zeros((len(caps_crane), count))
    sel_m = np.zeros((len(caps_mobile), count))
    need = np.full((count, 1), -1.0)
    flip = np.zeros((count, 1))
    for k, (i, j) in enumerate(pairs):
        cc, cm = caps_crane[i], caps_mobile[j]
        sel_c[i, k] = sel_m[j, k] = 1.0
        need[k, 0] = (cc.radius + cm.radius + margin) ** 2
        flip[k, 0] = float(np.linalg.norm(cc.b - cc.a) > np.linalg.norm(cm.b - cm.a))
    return {"sel_crane": sel_c, "sel_mobile": sel_m, "need": need, "flip": flip}


def self_pairs(robot: Robot, caps: Sequence[CapsuleDef]) -> list[tuple[int, int]]:
    """Capsule index pairs of one robot on different bodies whose shapes may not touch."""
    out = []
    for i, a in enumerate(caps):
        for j in range(i + 1, len(caps)):
            b = caps[j]
            if a.link == b.link or a.shape == b.shape:
                continue
            if frozenset((a.shape, b.shape)) in robot.allowed:
                continue
            out.append((i, j))
    return out


def self_rows(
    A: Any, B: Any, caps: Sequence[CapsuleDef], pairs: Sequence[tuple[int, int]], margin: float
) -> list[Any]:
    """Rows ``d² - (r_i + r_j + margin)² ≥ 0`` of one robot's capsule pairs at capsule ends
    ``A``, ``B`` (3, m): the shorter capsule's sampled points against the longer one's axis."""
    rows = []
    for i, j in pairs:
        ci, cj = caps[i], caps[j]
        need = (ci.radius + cj.radius + margin) ** 2
        li, lj = float(np.linalg.norm(ci.b - ci.a)), float(np.linalg.norm(cj.b - cj.a))
        short, long_ = (i, j) if li <= lj else (j, i)
        for u in _SAMPLES:
            pt = A[:, short] + u * (B[:, short] - A[:, short])
            rows.append(ft.point_segment_distance_sq(pt, A[:, long_], B[:, long_]) - need)
    return rows
