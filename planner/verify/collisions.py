"""Collisions over a step's dense states: broad phase with numpy, exact depth only near contact.

Every robot shape (tools and the crane's rope included) against every placed element, the
step's own element (at the stock, carried, let go), the ground, the keep-out zones, the
other robot's shapes and its own robot's shapes on other bodies; the step's element against
the placed elements, the ground and the keep-out zones.

The broad phase is the axis-aligned box of each body at each state, against the boxes of the
elements; a pair whose boxes do not meet cannot overlap. Pairs that meet go to coal, once per
distinct relative pose (a carried element does not move relative to the tool that holds it,
a base that stands still does not move relative to the elements around it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial

import numpy as np
from numpy.typing import NDArray

from planner.design import Design
from planner.verify.geometry import Meshes
from planner.verify.motion import States
from planner.verify.report import VerifyConfig
from planner.verify.robots import GROUND, VFleet, VRobot, VShape

Array = NDArray[np.float64]
#: (body a, body b) → (state index → depth, m).
Hits = dict[tuple[str, str], dict[int, float]]

#: Relative poses closer than this (m, or rad times a metre) are one pose for the exact check.
POSE_QUANTUM = 1e-5


def _meeting(
    lo: Array, hi: Array, plo: Array, phi: Array, chunk: int = 64
) -> dict[int, NDArray[np.int64]]:
    """Box ``j`` of (M, 3)-(M, 3) → the states whose box (N, 3)-(N, 3) meets it: the boxes
    swept by runs of ``chunk`` states first, then state by state against what those meet."""
    found: dict[int, list[NDArray[np.int64]]] = {}
    for s in range(0, len(lo), chunk):
        low, high = lo[s : s + chunk], hi[s : s + chunk]
        cand = np.flatnonzero(np.all((low.min(0) <= phi) & (plo <= high.max(0)), axis=1))
        if not len(cand):
            continue
        meet = np.all(
            (low[:, None] <= phi[cand][None]) & (plo[cand][None] <= high[:, None]), axis=2
        )
        for jj in np.flatnonzero(meet.any(axis=0)):
            found.setdefault(int(cand[jj]), []).append(s + np.flatnonzero(meet[:, jj]))
    return {j: np.concatenate(v) for j, v in found.items()}


def _pose_keys(T: Array) -> NDArray[np.int64]:
    """(N,) index of each pose's class of equal poses (to :data:`POSE_QUANTUM`)."""
    flat = np.round(T[:, :3, :].reshape(len(T), -1) / POSE_QUANTUM).astype(np.int64)
    _, inverse = np.unique(flat, axis=0, return_inverse=True)
    return np.asarray(inverse).reshape(-1)


def shape_box(s: VShape, T: Array) -> tuple[Array, Array]:
    """(N, 3) lower and upper corners of shape ``s`` at world poses ``T`` (N, 4, 4)."""
    c = T[:, :3, 3]
    if s.kind == "capsule":
        h = T[:, :3, 2] * (s.length / 2)
        a, b = c - h, c + h
        return np.minimum(a, b) - s.radius, np.maximum(a, b) + s.radius
    if s.kind == "sphere":
        return c - s.radius, c + s.radius
    return c - s.reach, c + s.reach


def lowest(s: VShape, T: Array) -> Array:
    """(N,) lowest height of shape ``s`` at world poses ``T`` (N, 4, 4)."""
    c, R = T[:, :3, 3], T[:, :3, :3]
    if s.kind in ("capsule", "cylinder"):
        hz = np.abs(R[:, 2, 2]) * s.length / 2
        if s.kind == "capsule":
            return c[:, 2] - hz - s.radius
        return c[:, 2] - hz - s.radius * np.sqrt(np.clip(1 - R[:, 2, 2] ** 2, 0.0, 1.0))
    if s.kind == "sphere":
        return c[:, 2] - s.radius
    if s.kind == "box":
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        pts = corners * (s.size / 2)
    else:
        pts = s.points
    z: Array = (R[:, 2, :] @ pts.T).min(axis=1) + c[:, 2]
    return z


@dataclass
class World:
    """The placed elements and the site, and the depth queries against them."""

    design: Design
    fleet: VFleet
    config: VerifyConfig
    meshes: Meshes = field(init=False)
    placed: list[str] = field(default_factory=list)
    lo: Array = field(default_factory=lambda: np.zeros((0, 3)))
    hi: Array = field(default_factory=lambda: np.zeros((0, 3)))
    exact: int = 0
    _baseline: dict[tuple[str, str], float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.meshes = Meshes(self.design)
        self.ground = float(self.design.site.ground_z)
        self.keep_outs = [
            (f"keep-out:{k.name}", np.asarray(k.min, float), np.asarray(k.max, float))
            for k in self.design.site.keep_out
        ]
        self.pairs = _shape_pairs(self.fleet)

    def place(self, eid: str) -> None:
        """An element now stands at its target."""
        box = self.design.element(eid).aabb_world
        self.placed.append(eid)
        self.lo = np.vstack([self.lo, box[0]])
        self.hi = np.vstack([self.hi, box[1]])

    def baseline(self, a: str, b: str) -> float:
        """How deep elements a and b overlap at their targets (what the design accepts)."""
        key = (a, b) if a < b else (b, a)
        if key not in self._baseline:
            ea, eb = self.design.element(a), self.design.element(b)
            self._baseline[key] = self.meshes.element_depth(
                a, ea.T_world_element, b, eb.T_world_element
            )
        return self._baseline[key]

    def _exact(
        self,
        hits: Hits,
        pair: tuple[str, str],
        ks: NDArray[np.int64],
        rel: Array,
        depth: Callable[[int], float],
        limit: float,
    ) -> None:
        """Exact depth at states ``ks``, once per distinct relative pose ``rel`` (K, 4, 4)."""
        if len(ks) == 0:
            return
        keys = _pose_keys(rel)
        seen: dict[int, float] = {}
        for k, key in zip(ks, keys, strict=True):
            d = seen.get(int(key))
            if d is None:
                self.exact += 1
                d = seen[int(key)] = depth(int(k))
            if d > limit:
                hits.setdefault(pair, {})[int(k)] = d

    def check(self, s: States, eid: str, skip_placed: frozenset[str] = frozenset()) -> Hits:
        """Every pair deeper than its tolerance at the states of one step."""
        cfg = self.config
        hits: Hits = {}
        T_e = s.T_element
        labels = np.array([f"stock:{eid}", f"held:{eid}", f"element:{eid}"])[s.phase]
        e = self.design.element(eid)
        V = np.asarray(e.vertices, dtype=float)
        elo_l, ehi_l = V.min(axis=0), V.max(axis=0)
        corners = np.array(
            [
                [x, y, z]
                for x in (elo_l[0], ehi_l[0])
                for y in (elo_l[1], ehi_l[1])
                for z in (elo_l[2], ehi_l[2])
            ]
        )
        Cw = np.einsum("nij,kj->nki", T_e[:, :3, :3], corners) + T_e[:, None, :3, 3]
        elo, ehi = Cw.min(axis=1), Cw.max(axis=1)
        placed = [i for i, p in enumerate(self.placed) if p not in skip_placed and p != eid]
        plo, phi = self.lo[placed], self.hi[placed]
        shapes: list[tuple[VRobot, VShape, Array, Array, Array]] = []
        for r in self.fleet.robots:
            if r.name not in s.bodies:
                continue
            for sh in r.shapes:
                T = s.bodies[r.name][:, sh.body] @ sh.T_body
                lo, hi = shape_box(sh, T)
                shapes.append((r, sh, T, lo, hi))
        for r, sh, T, lo, hi in shapes:
            name = f"{r.name}/{sh.name}"
            tool = sh.name in r.tool_shapes
            limit = cfg.grasp_tolerance if tool else cfg.robot_tolerance
            # placed elements
            if placed:
                for j, meet in _meeting(lo, hi, plo, phi).items():
                    pid = self.placed[placed[j]]
                    Tp = self.design.element(pid).T_world_element
                    self._exact(
                        hits,
                        (name, f"element:{pid}"),
                        meet,
                        T[meet],
                        partial(self._shape_at, sh, T, pid, Tp),
                        limit,
                    )
            # the step's element, wherever it is
            meet = np.flatnonzero(np.all((lo <= ehi) & (elo <= hi), axis=1))
            if len(meet):
                rel = np.linalg.inv(T_e[meet]) @ T[meet]
                found: Hits = {}
                self._exact(
                    found,
                    (name, "step"),
                    meet,
                    rel,
                    partial(self._shape_at, sh, T, eid, T_e),
                    limit,
                )
                for k, d in found.get((name, "step"), {}).items():
                    hits.setdefault((name, str(labels[k])), {})[k] = d
            # the ground
            if frozenset((sh.name, GROUND)) not in r.allowed:
                depth = self.ground - lowest(sh, T)
                for kk in np.flatnonzero(depth > cfg.robot_tolerance):
                    hits.setdefault((name, GROUND), {})[int(kk)] = float(depth[kk])
            for kname, klo, khi in self.keep_outs:
                meet = np.flatnonzero(np.all((lo <= khi) & (klo <= hi), axis=1))
                self._exact(
                    hits,
                    (name, kname),
                    meet,
                    T[meet],
                    partial(self._box_at, sh, T, klo, khi),
                    cfg.robot_tolerance,
                )
        # robot shape pairs
        index = {(r.name, sh.name): i for i, (r, sh, *_rest) in enumerate(shapes)}
        for a, b in self.pairs:
            if a not in index or b not in index:
                continue
            _ra, sa, Ta, la, ha = shapes[index[a]]
            _rb, sb, Tb, lb, hb = shapes[index[b]]
            meet = np.flatnonzero(np.all((la <= hb) & (lb <= ha), axis=1))
            if len(meet):
                rel = np.linalg.inv(Ta[meet]) @ Tb[meet]
                self._exact(
                    hits,
                    (f"{a[0]}/{a[1]}", f"{b[0]}/{b[1]}"),
                    meet,
                    rel,
                    partial(self._pair_at, sa, Ta, sb, Tb),
                    cfg.robot_tolerance,
                )
        # the step's element against the placed ones, the ground, the keep-outs
        if placed:
            for j, ks in _meeting(elo, ehi, plo, phi).items():
                pid = self.placed[placed[j]]
                Tp = self.design.element(pid).T_world_element
                limit = cfg.element_tolerance + self.baseline(eid, pid)
                found = {}
                self._exact(
                    found,
                    ("step", pid),
                    ks,
                    T_e[ks],
                    partial(self._element_at, eid, T_e, pid, Tp),
                    limit,
                )
                for k, d in found.get(("step", pid), {}).items():
                    hits.setdefault((str(labels[k]), f"element:{pid}"), {})[k] = d
        low = np.flatnonzero(elo[:, 2] < self.ground + cfg.element_tolerance)
        if len(low):
            Vw = np.einsum("nij,kj->nki", T_e[low, :3, :3], V) + T_e[low, None, :3, 3]
            z_target = float(e.vertices_world[:, 2].min())
            allowed = cfg.element_tolerance + max(0.0, self.ground - z_target)
            depth = self.ground - Vw[:, :, 2].min(axis=1)
            for kk, d in zip(low, depth, strict=True):
                if d > allowed:
                    hits.setdefault((str(labels[kk]), GROUND), {})[int(kk)] = float(d)
        for kname, klo, khi in self.keep_outs:
            ks = np.flatnonzero(np.all((elo <= khi) & (klo <= ehi), axis=1))
            for kk in ks:
                P = V @ T_e[kk, :3, :3].T + T_e[kk, :3, 3]
                inner = np.all((klo < P) & (khi > P), axis=1)
                if inner.any():
                    dk = float(np.min(np.minimum(P[inner] - klo, khi - P[inner]), axis=1).max())
                    if dk > cfg.element_tolerance:
                        hits.setdefault((str(labels[kk]), kname), {})[int(kk)] = dk
        return hits

    def _shape_at(self, sh: VShape, T: Array, eid: str, T_e: Array, k: int) -> float:
        return self.meshes.shape_depth(sh, T[k], eid, T_e[k] if T_e.ndim == 3 else T_e)

    def _box_at(self, sh: VShape, T: Array, lo: Array, hi: Array, k: int) -> float:
        return self.meshes.shape_box(sh, T[k], lo, hi)

    def _pair_at(self, sa: VShape, Ta: Array, sb: VShape, Tb: Array, k: int) -> float:
        return self.meshes.shape_pair(sa, Ta[k], sb, Tb[k])

    def _element_at(self, a: str, T_a: Array, b: str, T_b: Array, k: int) -> float:
        return self.meshes.element_depth(a, T_a[k], b, T_b)


def _shape_pairs(fleet: VFleet) -> list[tuple[tuple[str, str], tuple[str, str]]]:
    """Shape pairs that may not touch: of one robot on different bodies and not allowed, and
    of two robots (all)."""
    out = []
    every = [(r, sh) for r in fleet.robots for sh in r.shapes]
    for i, (ra, sa) in enumerate(every):
        for rb, sb in every[i + 1 :]:
            if ra is rb and (sa.body == sb.body or frozenset((sa.name, sb.name)) in ra.allowed):
                continue
            out.append(((ra.name, sa.name), (rb.name, sb.name)))
    return out
