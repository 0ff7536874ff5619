"""The slots of P_full's phase NLP: which pairs its collision rows carry, and their planes
(paper §III-B: the collision avoidance of g_path ≤ 0, linearised about the current iterate).

Owns :class:`_PhaseSolver`, the host side of :mod:`planner.bounds.full.nlp`: from the geometry
of an iterate it picks, per step, the nearest (capsule, obstacle), (element, obstacle) and
(capsule, element) pairs, coal's nearest points (:mod:`planner.bounds.full.distances`) giving
each a plane with the obstacle behind it, and the nearest (crane capsule, mobile capsule)
pairs (:mod:`planner.nlp.pairs`). A pair closer than the margin at a fixed end (a tool
touching the element it takes or lets go, an element beside its neighbours at its target)
keeps, in the ``contact_steps`` steps next to that end, only the clearance it has there. A
collision the exact check found with a pair the NLP did not carry is forced into the slots of
the steps around it (KOMO's way of activating collision pairs).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from planner.bounds.full.cache import PathCache
from planner.bounds.full.check import PathHit
from planner.bounds.full.nlp import PhaseShape
from planner.bounds.full.phases import Phase
from planner.config import PlannerConfig
from planner.nlp.construction import robot_capsules
from planner.nlp.instance import Polytope, pad_vertices
from planner.nlp.pairs import nearest_robot_pairs, robot_pair_values
from planner.problem import BoundProblem

Array = NDArray[np.float64]

#: A slot candidate: (score (its distance; -inf when forced), capsule index, unit normal
#: (3,) pointing from the obstacle to the capsule, offset the points keep along it).
_Candidate = tuple[float, int, Array, float]


class _PhaseSolver:
    """Fills the slots of one phase NLP from an iterate and forces into them the pairs the exact
    check found (:func:`planner.bounds.full.solver.solve_phase` solves and refines)."""

    def __init__(
        self,
        problem: BoundProblem,
        cache: PathCache,
        phase: Phase,
        steps: int,
        config: PlannerConfig,
    ) -> None:
        opt = config.paths.full
        self.problem, self.phase, self.opt = problem, phase, opt
        fleet = problem.fleet
        self.fleet = fleet
        ws = problem.workspace
        hulls = problem.scene.hulls.values()
        V = min(config.nlp.max_vertices, max(len(h.vertices) for h in hulls))
        caps = {r.name: robot_capsules(r) for r in (fleet.crane, fleet.mobile)}
        slots = tuple((a, min(opt.robot_slots, 3 * len(caps[a]))) for a in phase.moving)
        self.shape = PhaseShape(
            phase.moving,
            steps,
            V,
            slots,
            opt.element_slots,
            opt.element_capsules,
            opt.robot_pairs,
        )
        self.nlp = cache.nlp(fleet, self.shape, opt, config.nlp.compile_dir)
        self.checker = cache.checker(problem)
        hull = problem.scene.hulls[phase.element]
        self.e_verts = hull.vertices
        self.distances = cache.distances(problem)
        G = np.eye(4) if phase.grasp is None else phase.grasp
        Sx = np.eye(4) if phase.T_static is None else phase.T_static
        mode = np.zeros((len(phase.moving) + 1, 1))
        if phase.holder is None:
            mode[-1] = 1.0
        else:
            mode[phase.moving.index(phase.holder)] = 1.0
        base: dict[str, Array] = {
            "ground_z": np.array([[problem.scene.ground_z]]),
            "elem/verts": pad_vertices(hull.vertices, V),
            "elem/G_R": G[:3, :3],
            "elem/G_p": G[:3, 3].reshape(3, 1),
            "elem/S_R": Sx[:3, :3],
            "elem/S_p": Sx[:3, 3].reshape(3, 1),
            "elem/mode": mode,
        }
        for a in (fleet.crane.name, fleet.mobile.name):
            base[f"q0/{a}"] = np.asarray(phase.q0[a], dtype=float).reshape(-1, 1)
        self.base = base
        self.p_layout = self.nlp.komo.p
        self.p0 = self.p_layout.pack(base)
        ids = sorted(phase.placed)
        self.pool: list[Polytope] = [ws.polytope(i) for i in ids] + ws.keep_outs()
        self.pool_boxes = (
            np.stack([ob.box for ob in self.pool]) if self.pool else np.zeros((0, 2, 3))
        )

    # -- packing --------------------------------------------------------------------------

    def pack(self, Q: Mapping[str, Array]) -> Array:
        """The variable vector of a path guess (agent → (n + 1, n_dof))."""
        xv = {}
        for a in self.phase.moving:
            for t in range(1, self.shape.steps + 1):
                xv[f"q/{a}/{t}"] = Q[a][t].reshape(-1, 1)
        return self.nlp.komo.x.pack(xv)

    def unpack(self, x: Array) -> dict[str, Array]:
        """agent → (n + 1, n_dof) waypoints of a variable vector."""
        blocks = self.nlp.komo.x.index()
        out = {}
        for a in self.phase.q0:
            rows = [np.asarray(self.phase.q0[a], dtype=float)]
            for t in range(1, self.shape.steps + 1):
                b = blocks.get(f"q/{a}/{t}")
                rows.append(rows[-1] if b is None else b.take(x).ravel())
            out[a] = np.vstack(rows)
        return out

    # -- slots ----------------------------------------------------------------------------

    def _near_end(self, s: int) -> list[int]:
        """Fixed waypoints (0 and/or n) within ``contact_steps`` of step s."""
        n, c = self.shape.steps, self.opt.contact_steps
        out = []
        if s < c:
            out.append(0)
        if s >= n - c:
            out.append(n)
        return out

    def slots(
        self, x: Array, forced: Mapping[tuple[int, str], set[tuple[str, str]]]
    ) -> tuple[Array, Array]:
        """Parameters of every slot from the geometry at ``x`` (the nearest pairs and their
        planes), and the mask of variables held fixed (the phase's end)."""
        shape, phase = self.shape, self.phase
        caps_geo, poses = self.nlp.evaluate(x, self.p0)
        values = dict(self.base)
        xb = self.nlp.komo.x.index()
        fixed = np.zeros(self.nlp.komo.x.size, dtype=bool)
        for a in phase.moving:
            b = xb[f"q/{a}/{shape.steps}"]
            fixed[b.start : b.start + b.size] = True
        n = shape.steps
        names = list(self.nlp.capsules)
        for s in range(n):
            ends_fixed = self._near_end(s)
            for a, S_a in shape.robot_slots:
                cands = self._robot_candidates(
                    s, a, caps_geo[a], ends_fixed, forced.get((s, a), set())
                )
                self._fill(f"pairs/{a}/{s}", cands, S_a, len(self.nlp.capsules[a]), values)
            self._element_slots(s, poses, ends_fixed, forced.get((s, "element"), set()), values)
            cands = self._capsule_candidates(
                s, caps_geo, poses, names, ends_fixed, forced.get((s, "ecaps"), set())
            )
            n_caps = sum(len(self.nlp.capsules[a]) for a in names)
            self._fill(f"ecaps/{s}", cands, shape.element_capsules, n_caps, values)
            if s + 1 < n:
                self._robot_pairs(s + 1, caps_geo, forced.get((s + 1, "robots"), set()), values)
        return self.p_layout.pack(values), fixed

    def _plane_of(self, s: int, found: Sequence[tuple[float, Array]]) -> tuple[float, Array]:
        """The distance of a pair over step s and the normal of its plane: from a fixed end of
        the step if it has one — its points cannot move, so the plane must suit them, and a
        guess that runs through the obstacle has a meaningless penetration normal — else from
        the nearer waypoint."""
        d = min(f[0] for f in found)
        fixed = self._fixed_in(s)
        if fixed:
            return d, found[fixed[0] - s][1]
        return d, min(found, key=lambda f: f[0])[1]

    def _fixed_in(self, s: int) -> list[int]:
        """The fixed waypoints (0, n_t) among step s's two."""
        return [t for t in (s, s + 1) if t in (0, self.shape.steps)]

    def _gap(self, d_end: float, fixed: Sequence[Array], normal: Array, base: float) -> float:
        """The clearance a slot keeps in front of its plane.

        The margin; next to a fixed end where the pair is closer than the margin (a touch,
        neighbours at the target), what it has there less a hair (the ends are fixed: the
        path only may not go deeper than they are); and never more than the fixed points of
        the step have in front of this plane (rows of constants must hold).
        """
        m = self.opt.margin
        gap = m if d_end >= m else d_end - 2e-4
        for P in fixed:
            gap = min(gap, float(np.min(np.atleast_2d(P) @ normal)) - base - 1e-4)
        return gap

    def _near(self, lo: Array, hi: Array) -> NDArray[np.int64]:
        """Indices of pool obstacles whose box meets [lo, hi]."""
        if not self.pool:
            return np.zeros(0, dtype=np.int64)
        B = self.pool_boxes
        return np.flatnonzero(np.all(B[:, 0] <= hi, axis=1) & np.all(B[:, 1] >= lo, axis=1))

    def _robot_candidates(
        self,
        s: int,
        agent: str,
        geo: Array,
        ends_fixed: Sequence[int],
        forced: set[tuple[str, str]],
    ) -> list[_Candidate]:
        """(a): (capsule, obstacle) pairs of an agent near step s, with their planes."""
        opt, dist = self.opt, self.distances
        caps = self.nlp.capsules[agent]
        out: list[_Candidate] = []
        for ci, c in enumerate(caps):
            E = geo[[s, s + 1], ci].reshape(-1, 3)
            lo = E.min(axis=0) - c.radius - opt.prefilter
            hi = E.max(axis=0) + c.radius + opt.prefilter
            for oi in self._near(lo, hi):
                ob = self.pool[oi]
                key = (c.shape, ob.name)
                found = [dist.capsule_obstacle(geo[t, ci], c.radius, ob.name) for t in (s, s + 1)]
                d, normal = self._plane_of(s, found)
                if key not in forced and d > opt.prefilter:
                    continue
                d_end = min(
                    (dist.capsule_obstacle(geo[e, ci], c.radius, ob.name)[0] for e in ends_fixed),
                    default=math.inf,
                )
                base = float(np.max(ob.vertices @ normal)) + c.radius
                fixed_pts = [geo[t, ci] for t in self._fixed_in(s)]
                offset = base + self._gap(d_end, fixed_pts, normal, base)
                out.append((-math.inf if key in forced else d, ci, normal, offset))
        return out

    def _capsule_candidates(
        self,
        s: int,
        caps_geo: Mapping[str, Array],
        poses: Array,
        names: Sequence[str],
        ends_fixed: Sequence[int],
        forced: set[tuple[str, str]],
    ) -> list[_Candidate]:
        """(c): capsules near the element over step s, with planes in the element's frame."""
        opt, phase, dist = self.opt, self.phase, self.distances
        flat = [(a, i, c) for a in names for i, c in enumerate(self.nlp.capsules[a])]
        Y = self.e_verts
        lo_e, hi_e = Y.min(axis=0), Y.max(axis=0)
        out: list[_Candidate] = []
        for kk, (a, i, c) in enumerate(flat):
            if c.tool and a == phase.holder:
                continue  # the holder's tool touches what it holds (Table I stable)
            local = {}
            for t in {s, s + 1, *ends_fixed}:
                T = poses[t]
                local[t] = (caps_geo[a][t, i] - T[:3, 3]) @ T[:3, :3]
            E = np.concatenate([local[s], local[s + 1]])
            if np.any(E.min(axis=0) - c.radius - opt.prefilter > hi_e) or np.any(
                E.max(axis=0) + c.radius + opt.prefilter < lo_e
            ):
                continue
            key = (c.shape, "")
            found = [dist.capsule_element(local[t], c.radius, phase.element) for t in (s, s + 1)]
            d, normal = self._plane_of(s, found)
            if key not in forced and d > opt.prefilter:
                continue
            d_end = min(
                (dist.capsule_element(local[e], c.radius, phase.element)[0] for e in ends_fixed),
                default=math.inf,
            )
            base = float(np.max(Y @ normal)) + c.radius
            fixed_pts = [local[t] for t in self._fixed_in(s)]
            offset = base + self._gap(d_end, fixed_pts, normal, base)
            out.append((-math.inf if key in forced else d, kk, normal, offset))
        return out

    def _fill(
        self,
        name: str,
        cands: list[_Candidate],
        count: int,
        n_caps: int,
        values: dict[str, Array],
    ) -> None:
        """Write the ``count`` nearest candidates into the slots ``name``."""
        chosen = sorted(cands, key=lambda c: (c[0], c[1]))[:count]
        sel = np.zeros((n_caps, count))
        w = np.zeros((3, count))
        c = np.full((count, 1), -1.0)
        for j, (_, ci, normal, offset) in enumerate(chosen):
            sel[ci, j] = 1.0
            w[:, j] = normal
            c[j, 0] = offset
        values[f"{name}/sel"] = sel
        values[f"{name}/w"] = w
        values[f"{name}/c"] = c

    def _element_slots(
        self,
        s: int,
        poses: Array,
        ends_fixed: Sequence[int],
        forced: set[tuple[str, str]],
        values: dict[str, Array],
    ) -> None:
        """(b): obstacles near the held element over step s, with their planes."""
        opt, dist = self.opt, self.distances
        SE = self.shape.element_slots
        w = np.zeros((3, SE))
        c = np.full((SE, 1), -1.0)
        if self.phase.holder is not None and self.pool:
            W = [self.e_verts @ poses[t][:3, :3].T + poses[t][:3, 3] for t in (s, s + 1)]
            Vall = np.concatenate(W)
            near = self._near(Vall.min(axis=0) - opt.prefilter, Vall.max(axis=0) + opt.prefilter)
            scored = []
            eid = self.phase.element
            for oi in near:
                ob = self.pool[oi]
                found = [dist.element_obstacle(eid, poses[t], ob.name) for t in (s, s + 1)]
                d, normal = self._plane_of(s, found)
                key = ("", ob.name)
                if key not in forced and d > opt.prefilter:
                    continue
                d_end = min(
                    (dist.element_obstacle(eid, poses[e], ob.name)[0] for e in ends_fixed),
                    default=math.inf,
                )
                base = float(np.max(ob.vertices @ normal))
                fixed_pts = [W[t - s] for t in self._fixed_in(s)]
                offset = base + self._gap(d_end, fixed_pts, normal, base)
                scored.append((-math.inf if key in forced else d, ob.name, normal, offset))
            scored.sort(key=lambda r: (r[0], r[1]))
            for j, (_, _, normal, offset) in enumerate(scored[:SE]):
                w[:, j] = normal
                c[j, 0] = offset
        values[f"eslots/{s}/w"] = w
        values[f"eslots/{s}/c"] = c

    def _robot_pairs(
        self,
        t: int,
        caps_geo: Mapping[str, Array],
        forced: set[tuple[str, str]],
        values: dict[str, Array],
    ) -> None:
        """(e): the nearest (crane capsule, mobile capsule) pairs at waypoint t."""
        opt = self.opt
        crane, mobile = self.fleet.crane.name, self.fleet.mobile.name
        cc, cm = self.nlp.capsules[crane], self.nlp.capsules[mobile]
        SR = self.shape.robot_pairs
        pairs = nearest_robot_pairs(
            cc, caps_geo[crane][t], cm, caps_geo[mobile][t], opt.prefilter, SR, forced
        )
        for name, v in robot_pair_values(cc, cm, pairs, SR, opt.margin).items():
            values[f"rpairs/{t}/{name}"] = v

    # -- forcing pairs the exact check found ----------------------------------------------

    def force(
        self,
        hits: Sequence[PathHit],
        t_end: float,
        forced: dict[tuple[int, str], set[tuple[str, str]]],
    ) -> bool:
        """Add the pairs of ``hits`` to the slots of the steps around them; True if any is new."""
        n = self.shape.steps
        new = False
        for h in hits:
            s0 = min(n - 1, int(h.time / max(t_end, 1e-12) * n))
            for a, b in h.pairs:
                key: tuple[str, tuple[str, str]] | None = None
                if b.startswith(("element:", "keep-out:")) and "/" in a:
                    agent, shape = a.split("/", 1)
                    if agent in self.phase.moving:
                        key = (agent, (shape, b))
                elif a.startswith("held:") and b.startswith(("element:", "keep-out:")):
                    key = ("element", ("", b))
                elif b.startswith(("held:", "stock:")) and "/" in a:
                    key = ("ecaps", (a.split("/", 1)[1], ""))
                elif "/" in a and "/" in b and a.split("/")[0] != b.split("/")[0]:
                    ca_, cb_ = (a, b) if a.startswith(self.fleet.crane.name) else (b, a)
                    key = ("robots", (ca_.split("/", 1)[1], cb_.split("/", 1)[1]))
                if key is None:
                    continue
                for s in range(max(0, s0 - 1), min(n, s0 + 2)):
                    group = key[0]
                    index = s if group != "robots" else max(1, min(n - 1, s))
                    bucket = forced.setdefault((index, group), set())
                    if key[1] not in bucket:
                        bucket.add(key[1])
                        new = True
        return new
