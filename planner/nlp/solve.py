"""One attempt at a construction NLP: guess, obstacle slots, IPOPT, exact check by coal.

§III-B bounds are lower bounds only if their answers are honest: a solution the NLP accepts
but coal rejects is not a solution. So every IPOPT result is replayed in the collision world at
every waypoint (joint limits, collisions with the tolerance of :class:`planner.scene.Scene`,
touch and fitPose residuals). A collision with an obstacle the NLP did not carry (the slots are
filled with the obstacles nearest to the guess) adds that obstacle and solves again from the
current iterate, KOMO's way of activating collision pairs; any other rejection fails the
attempt, and the bound restarts (§IV-E).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from planner import constants as K
from planner.config import PlannerConfig
from planner.nlp.construction import (
    PAD,
    BoundKind,
    CapsuleDef,
    ConstructionNlp,
    NlpShape,
    Waypoint,
    lean_shape,
    pair_slots,
    slot_faces,
)
from planner.nlp.grasp import CraneHold, crane_hold
from planner.nlp.guess import construction_guess
from planner.nlp.instance import (
    ElementData,
    Polytope,
    element_data,
    element_params,
    element_slot_params,
    pad_planes,
    planes_world,
    separating_guess,
)
from planner.nlp.komo import KomoSolution
from planner.nlp.pairs import nearest_robot_pairs, robot_pair_values
from planner.nlp.workspace import Workspace
from planner.scene import Collision, Held, State

Array = NDArray[np.float64]
log = logging.getLogger(__name__)

#: Re-solves per attempt after coal found a collision with an obstacle outside the slots.
MAX_REFINEMENTS = 3


@dataclass(frozen=True)
class AttemptReport:
    """The outcome of one attempt.

    Attributes:
        ok: the solution passed the exact check.
        reason: what went wrong, in words (empty when ok).
        q: agent → (T + 1, n_dof) joint values at the start and at waypoints 1 … T.
        element_poses: element id → (T, 4, 4) poses (NaN where the element is not an object).
        grasps: element id → agent → (4, 4) T_tool_element of each grasp.
        cost: objective value.
        nlp_status: IPOPT's return status of the last solve.
        violation: largest constraint violation of the last solve.
        worst: name of the constraint rows with that violation.
        waypoint: waypoint of the rejection (1-based), or None.
        action: the action switching there, or None.
        element: id of the element of that action, or None.
        collisions: what coal found there.
        limit_violations: joints outside their limits there.
        solves: IPOPT solves in this attempt.
        iterations: IPOPT iterations in this attempt.
        base_xy: (2,) the mobile robot's base translation the guess used.
        slung: elements the crane hangs from its sling.
    """

    ok: bool
    reason: str
    q: Mapping[str, Array] | None = None
    element_poses: Mapping[str, Array] = field(default_factory=dict)
    grasps: Mapping[str, Mapping[str, Array]] = field(default_factory=dict)
    cost: float = float("nan")
    nlp_status: str = ""
    violation: float = float("nan")
    worst: str = ""
    waypoint: int | None = None
    action: str | None = None
    element: str | None = None
    collisions: tuple[Collision, ...] = ()
    limit_violations: tuple[str, ...] = ()
    solves: int = 0
    iterations: int = 0
    base_xy: Array = field(default_factory=lambda: np.zeros(2))
    slung: frozenset[str] = frozenset()


@dataclass(frozen=True)
class ConstructionTask:
    """The inputs of a construction NLP (numbers only).

    Attributes:
        kind: ``pose`` or ``seq``.
        elements: skeleton element ids, in order.
        placed: ids of the elements standing before the skeleton.
        start: agent → (n_dof,) configuration at the start.
        place_hint: agent → (n_dof,) a configuration placing the last element (e.g. P_pose's
            solution), used by the warm start instead of deriving one.
    """

    kind: BoundKind
    elements: tuple[str, ...]
    placed: frozenset[str]
    start: Mapping[str, Array]
    place_hint: Mapping[str, Array] | None = None


def _capsule_bound(a: Array, b: Array, planes: Array) -> float:
    """max_i min(n_i·a - d_i, n_i·b - d_i): a lower bound on a segment's distance to a polytope."""
    va = planes[:, :3] @ a - planes[:, 3]
    vb = planes[:, :3] @ b - planes[:, 3]
    return float(np.max(np.minimum(va, vb)))


def _nearest_pairs(
    caps: Sequence[CapsuleDef],
    ends: Array,
    pool: Sequence[Polytope],
    radius: float,
    count: int,
    forced: set[tuple[str, str]],
) -> list[tuple[int, Polytope]]:
    """The ``count`` (capsule, obstacle) pairs nearest to each other, forced pairs first."""
    if not pool:
        return []
    radii = np.array([c.radius for c in caps])
    lo = (ends.min(axis=1) - radii[:, None]).min(axis=0) - radius
    hi = (ends.max(axis=1) + radii[:, None]).max(axis=0) + radius
    boxes = np.stack([ob.box for ob in pool])
    near = np.all(boxes[:, 0] <= hi, axis=1) & np.all(boxes[:, 1] >= lo, axis=1)
    wanted = {o for _, o in forced}
    shapes = [c.shape for c in caps]
    scored = []
    for k in np.flatnonzero(near | np.array([ob.name in wanted for ob in pool])):
        ob = pool[int(k)]
        # Every capsule's bound at once: (m, f) plane values of both ends, min, then max.
        va = ends[:, 0] @ ob.planes[:, :3].T - ob.planes[:, 3]
        vb = ends[:, 1] @ ob.planes[:, :3].T - ob.planes[:, 3]
        gaps = np.max(np.minimum(va, vb), axis=1) - radii
        for i, gap in enumerate(gaps):
            if (shapes[i], ob.name) in forced:
                scored.append((-np.inf, i, ob))
            elif gap <= radius:
                scored.append((float(gap), i, ob))
    scored.sort(key=lambda s: (s[0], s[1], s[2].name))
    return [(i, ob) for _, i, ob in scored[:count]]


def facing_planes(planes: Array, ends: Array, count: int) -> Array:
    """The ``count`` planes (n, d) of a polytope a segment (its two ends) is farthest in front
    of: the ones its distance bound max_i min(n_i·a - d_i, n_i·b - d_i) is taken over."""
    if len(planes) <= count:
        return planes
    values = np.min(ends @ planes[:, :3].T - planes[:, 3], axis=0)
    return planes[np.sort(np.argsort(-values, kind="stable")[:count])]


def _select(
    boxes: Sequence[Array], pool: Sequence[Polytope], radius: float, count: int, forced: set[str]
) -> list[Polytope]:
    """The ``count`` obstacles of ``pool`` nearest to the boxes (within radius), forced first."""
    if not pool:
        return []
    B = np.stack([ob.box for ob in pool])  # (n, 2, 3)
    gap = np.full(len(pool), np.inf)
    for b in boxes:
        d = np.maximum(0.0, np.maximum(b[0] - B[:, 1], B[:, 0] - b[1]))
        gap = np.minimum(gap, np.linalg.norm(d, axis=1))
    scored = []
    for k, ob in enumerate(pool):
        if ob.name in forced:
            scored.append((-1.0, ob.name, ob))
        elif gap[k] <= radius:
            scored.append((float(gap[k]), ob.name, ob))
    scored.sort(key=lambda s: (s[0], s[1]))
    return [s[2] for s in scored[:count]]


class ConstructionAttempt:
    """Solves one task from one guess, refining its obstacle slots with coal's findings."""

    def __init__(self, ws: Workspace, task: ConstructionTask, config: PlannerConfig) -> None:
        """Prepare the compiled NLP and the element data of a task."""
        self.ws, self.task, self.config = ws, task, config
        cfg = config.nlp
        full = ws.shape(task.kind, len(task.elements), cfg)
        lean = lean_shape(full, cfg)
        # The shapes tried in turn: the lean one first, the full one once coal finds a
        # collision the lean one did not carry (see ``NlpConfig.lean_obstacle_slots``).
        self.shapes: list[NlpShape] = [lean, full] if lean != full else [full]
        self._use(self.shapes[0])
        self.data: list[ElementData] = [
            element_data(ws.design, ws.scene, eid, self.shape, cfg.smooth_k)
            for eid in task.elements
        ]
        self.crane, self.mobile = ws.fleet.crane.name, ws.fleet.mobile.name
        base: dict[str, Array] = {
            "ground_z": np.array([[ws.scene.ground_z]]),
            "grasp_tol": np.array([[max(0.0, config.scene.grasp_tolerance - K.GRASP_MARGIN)]]),
        }
        crane = ws.fleet.crane
        # How the crane takes each element at the stock: a face its hook meets squarely, or
        # its sling (planner.nlp.grasp).
        self.holds: list[CraneHold] = [
            crane_hold(
                d, crane, config.scene.grasp_tolerance, cfg.touch_min_width, crane.sling_drop
            )
            for d in self.data
        ]
        for name in (self.crane, self.mobile):
            base[f"q0/{name}"] = np.asarray(task.start[name], dtype=float).reshape(-1, 1)
        for j, d in enumerate(self.data):
            base.update(element_params(j, d))
        self.base_params = base
        self.skeleton_place = self._place_waypoints()
        # touch name → faces (plane indices) where the exact check found the tool above the
        # mesh: a face merged over a dished faceted surface stands clear of it in the middle.
        self._not_here: dict[str, set[int]] = {}
        self._face_of: dict[str, int] = {}  # touch name → the face ``_touch_face`` put it on

    def _use(self, shape: NlpShape) -> None:
        """Solve with the compiled NLP of ``shape`` from now on."""
        self.shape = shape
        self.cnlp: ConstructionNlp = self.ws.construction(shape, self.config.nlp)
        self._p_blocks = self.cnlp.komo.p.index()

    def _grow(self, x: Array) -> Array:
        """Move to the next larger shape; ``x`` carried over (joint values; the separating
        planes are guessed afresh by ``_slots``)."""
        old = self.cnlp.komo.x.unpack(x)
        self._use(self.shapes[self.shapes.index(self.shape) + 1])
        return self.cnlp.komo.x.pack({k: v for k, v in old.items() if k.startswith("q/")})

    def _place_waypoints(self) -> list[int]:
        if self.shape.kind == "pose":
            return [0] * (len(self.task.elements) - 1) + [1]
        return [4 * j + 4 for j in range(len(self.task.elements))]

    def _pool(self, t: int) -> list[Polytope]:
        """Obstacles at waypoint t: placed elements, earlier skeleton elements, keep-outs."""
        ids = set(self.task.placed)
        for j, eid in enumerate(self.task.elements):
            if self.skeleton_place[j] < t or (
                self.shape.kind == "pose" and j < len(self.task.elements) - 1
            ):
                ids.add(eid)
        return [self.ws.polytope(i) for i in sorted(ids)] + self.ws.keep_outs()

    def run(self, base_xy: Array | None, should_stop: Callable[[], bool]) -> AttemptReport:
        """One attempt: ``base_xy`` (2,) is the restart sample, None for the warm start."""
        cfg = self.config.nlp
        if self.shape.kind == "seq":
            for eid, hold in zip(self.task.elements, self.holds, strict=True):
                if not hold.square:  # no face the hook meets squarely, and no sling
                    words = f"the crane cannot take {eid!r} at the stock: {hold.why}"
                    return AttemptReport(False, words, action="pick", element=eid)
        obstacles_final = self._pool(len(self.cnlp.waypoints) + 1)
        hint = self.task.place_hint if base_xy is None else None
        guess = construction_guess(
            self.cnlp,
            self.data,
            [self.ws.scene.hulls[e] for e in self.task.elements],
            self.task.start,
            base_xy,
            {n: self.ws.ik(n) for n in (self.crane, self.mobile)},
            obstacles_final,
            self.ws.scene.ground_z,
            cfg,
            self._placing_valid,
            None if hint is None else hint.get(self.mobile),
            [h.plane if h.sling else None for h in self.holds],
        )
        self._use(self.shapes[0])
        xv: dict[str, Array] = {}
        for name in (self.crane, self.mobile):
            for t in range(1, self.cnlp.komo_steps + 1):
                xv[f"q/{name}/{t}"] = guess.q[name][t - 1].reshape(-1, 1)
        x = self.cnlp.komo.x.pack(xv)
        forced: dict[tuple[int, str], set[tuple[str, str]]] = {}
        iterations = 0
        report = AttemptReport(False, "not solved", base_xy=guess.base_xy)
        for solves in range(1, MAX_REFINEMENTS + len(self.shapes) + 1):
            p, x, fixed = self._slots(x, forced)
            if should_stop():
                return AttemptReport(False, "stopped", solves=solves - 1, base_xy=guess.base_xy)
            sol = self.cnlp.komo.solve(x, p, should_stop, fixed)
            iterations += sol.iterations
            x = sol.x
            if sol.violation > 10 * cfg.ipopt_constr_viol_tol:
                return AttemptReport(
                    False,
                    f"the NLP found no feasible point (IPOPT {sol.status}; rows {sol.worst} "
                    f"violated by {sol.violation:.3g})",
                    cost=sol.cost,
                    nlp_status=sol.status,
                    violation=sol.violation,
                    worst=sol.worst,
                    solves=solves,
                    iterations=iterations,
                    base_xy=guess.base_xy,
                )
            report, missing, retry = self._verify(sol, p)
            report = replace(report, solves=solves, iterations=iterations, base_xy=guess.base_xy)
            # A collision in the lean NLP's solution: the full one may carry the pair.
            grow = self.shape != self.shapes[-1] and bool(missing or report.collisions)
            if report.ok or not (missing or retry or grow):
                return report
            for key, names in missing.items():
                forced.setdefault(key, set()).update(names)
            if grow:
                x = self._grow(x)
        return report

    def _placing_valid(self, q: Array, element_id: str) -> bool:
        """Is the mobile robot at ``q`` clear of the world, the element at its target included
        (its tool may touch that element)?"""
        scene = self.ws.scene
        extra = [element_id] if element_id not in scene.placed else []
        scene.add_placed(extra)
        try:
            v = scene.check(State({self.mobile: q}))
        finally:
            scene.remove_placed(extra)
        robot = self.ws.fleet.mobile
        for c in v.collisions:
            names = {c.a, c.b}
            if f"element:{element_id}" in names and any(
                f"{self.mobile}/{s}" in names for s in robot.tool_shapes
            ):
                continue
            if any(n.startswith(f"{self.mobile}/") for n in names):
                return False
        return not v.limit_violations

    def _slots(
        self, x: Array, forced: Mapping[tuple[int, str], set[tuple[str, str]]]
    ) -> tuple[Array, Array, Array]:
        """Fill the pair slots from the geometry at ``x``.

        Returns (p, x with separating-plane guesses, mask of variables to hold fixed).
        """
        cfg = self.config.nlp
        shape = self.shape
        layout_p, layout_x = self.cnlp.komo.p, self.cnlp.komo.x
        p0 = layout_p.pack(self.base_params)
        geo = self.cnlp.evaluate(x, p0)
        values = dict(self.base_params)
        xv = layout_x.unpack(x)
        fixed = np.zeros(layout_x.size, dtype=bool)
        xblocks = layout_x.index()
        radius = cfg.prefilter_radius
        self._chosen = {}
        for wp in self.cnlp.waypoints:
            t = wp.t
            pool = self._pool(t)
            for name in (self.crane, self.mobile):
                if t in self.cnlp.idle[name]:
                    continue
                caps = self.cnlp.capsules[name]
                ends = geo[f"caps/{name}"][t - 1]
                S = pair_slots(shape, len(caps))
                pairs = _nearest_pairs(caps, ends, pool, radius, S, forced.get((t, name), set()))
                sel = np.zeros((len(caps), S))
                FS = slot_faces(shape)
                planes = np.zeros((S * FS, 4))
                planes[:, 3] = -PAD
                bias = np.zeros((S, 1))
                need = np.zeros((S, 1))
                for s_, (ci, ob) in enumerate(pairs):
                    sel[ci, s_] = 1.0
                    used = facing_planes(ob.planes[: shape.n_faces], ends[ci], FS)
                    P, b = pad_planes(used, FS, cfg.smooth_k)
                    planes[s_ * FS : (s_ + 1) * FS] = P
                    bias[s_, 0] = b
                    need[s_, 0] = caps[ci].radius + cfg.margin
                values[f"pairs/{name}/{t}/sel"] = sel
                values[f"pairs/{name}/{t}/planes"] = planes
                values[f"pairs/{name}/{t}/bias"] = bias
                values[f"pairs/{name}/{t}/need"] = need
                self._chosen[(t, name)] = {(caps[ci].shape, ob.name) for ci, ob in pairs}
            self._element_capsules(wp, geo, values, cfg.margin)
            self._touch_face(wp, geo, values)
            if f"rpairs/{t}/need" not in self._p_blocks:
                continue
            caps_c, caps_m = self.cnlp.capsules[self.crane], self.cnlp.capsules[self.mobile]
            rp = nearest_robot_pairs(
                caps_c,
                geo[f"caps/{self.crane}"][t - 1],
                caps_m,
                geo[f"caps/{self.mobile}"][t - 1],
                radius,
                shape.robot_pairs,
                forced.get((t, "robots"), set()),
            )
            rpv = robot_pair_values(caps_c, caps_m, rp, shape.robot_pairs, cfg.margin)
            values.update({f"rpairs/{t}/{k}": v for k, v in rpv.items()})
            self._chosen[(t, "robots")] = {(caps_c[ci].shape, caps_m[mi].shape) for ci, mi in rp}
            for pr in wp.present:
                if not pr.moving:
                    continue
                T_e = geo[f"element/{pr.index}"][t - 1]
                hull = self.ws.scene.hulls[self.task.elements[pr.index]]
                V = hull.vertices @ T_e[:3, :3].T + T_e[:3, 3]
                box = np.stack([V.min(axis=0), V.max(axis=0)])
                key = (t, f"element/{pr.index}")
                want = {o for _, o in forced.get(key, set())}
                chosen = _select([box], pool, radius, shape.element_slots, want)
                verts, active = element_slot_params(chosen, shape)
                values[f"eslots/{t}/{pr.index}/verts"] = verts
                values[f"eslots/{t}/{pr.index}/active"] = active
                name = f"sep/{t}/{pr.index}"
                xv[name] = separating_guess(V, chosen, shape, hull.planes[:, :3] @ T_e[:3, :3].T)
                values[f"sepref/{t}/{pr.index}"] = xv[name]
                blk = xblocks[name]
                mask = np.zeros(blk.shape, dtype=bool)
                mask[:, len(chosen) :] = True  # empty slots: their planes are held
                fixed[blk.start : blk.start + blk.size] = mask.ravel(order="F")
                self._chosen[key] = {("", ob.name) for ob in chosen}
        return layout_p.pack(values), layout_x.pack(xv), fixed

    def _touch_face(self, wp: Waypoint, geo: Mapping[str, Array], values: dict[str, Array]) -> None:
        """The face a touch at this waypoint is made on: the one the tool point is on now."""
        name = f"touch/{wp.action}/{wp.element}"
        if f"{name}/face" not in self._p_blocks:
            return
        agent = self.crane if wp.action == "pick" else self.mobile
        d = self.data[wp.element]
        if wp.action == "pick":
            hold = self.holds[wp.element]
            self._face_of[name] = hold.face
            mask = np.ones((len(d.planes), 1))
            if hold.sling:
                mask[:] = 0.0  # a level plane above the element: nothing to stay inside of
            else:
                mask[hold.face] = 0.0
            values[f"{name}/face"] = hold.plane.reshape(4, 1)
            values[f"{name}/mask"] = mask
            values[f"{name}/inset"] = np.zeros((len(d.planes), 1))
            return
        T_e = geo[f"element/{wp.element}"][wp.t - 1]
        tcp = geo[f"tool/{agent}"][wp.t - 1][:3, 3]
        if wp.action == "handover":
            # The grasp taken at the handover places the element: take its face from the
            # placing configuration, where the guess puts the tool on the chosen face.
            T_e = d.T_target
            tcp = geo[f"tool/{agent}"][self.skeleton_place[wp.element] - 1][:3, 3]
        local = np.linalg.solve(T_e[:3, :3], tcp - T_e[:3, 3])
        vals = d.planes[:, :3] @ local - d.planes[:, 3]
        # The face the tool is on: the plane it is nearest to among faces wide enough to
        # stand on (a sliver cannot take the inset).
        vals[d.widths < self.config.nlp.touch_min_width] = -np.inf
        # Not a face the tool was found above the mesh on (``_verify``), while there is another.
        not_here = sorted(self._not_here.get(name, ()))
        if np.isfinite(np.delete(vals, not_here)).any():
            vals[not_here] = -np.inf
        i = int(np.argmax(vals)) if np.isfinite(vals).any() else int(np.argmax(d.widths))
        self._face_of[name] = i
        mask = np.ones((len(d.planes), 1))
        mask[i] = 0.0
        values[f"{name}/face"] = d.planes[i].reshape(4, 1)
        values[f"{name}/mask"] = mask
        # The crane hangs the element at its centre of mass (it is lifted by slings, not a
        # fingertip): no inset; the gripper stands well inside the face it pushes on.
        wanted = 0.0 if agent == self.crane else self.config.nlp.touch_inset
        inset = min(wanted, 0.5 * d.widths[i])
        sines = np.linalg.norm(np.cross(d.planes[:, :3], d.planes[i, :3]), axis=1)
        values[f"{name}/inset"] = (inset * sines).reshape(-1, 1)

    def _element_capsules(
        self, wp: Waypoint, geo: Mapping[str, Array], values: dict[str, Array], margin: float
    ) -> None:
        """Fill the (capsule, present element) slots with the capsules nearest each element."""
        t = wp.t
        caps = [
            (n, i, c)
            for n in (self.crane, self.mobile)
            for i, c in enumerate(self.cnlp.capsules[n])
        ]
        SC = self.shape.element_capsules
        for pr in wp.present:
            T_e = geo[f"element/{pr.index}"][t - 1]
            planes = planes_world(self.data[pr.index].planes, T_e)
            scored = []
            for k_, (name, i, c) in enumerate(caps):
                if c.tool and name in pr.touching:
                    continue
                e = geo[f"caps/{name}"][t - 1, i]
                scored.append((_capsule_bound(e[0], e[1], planes) - c.radius, k_, c))
            scored.sort(key=lambda s_: (s_[0], s_[1]))
            sel = np.zeros((len(caps), SC))
            need = np.full((SC, 1), -PAD)
            for s_, (_, k_, c) in enumerate(scored[:SC]):
                sel[k_, s_] = 1.0
                need[s_, 0] = c.radius + margin
            values[f"ecaps/{t}/{pr.index}/sel"] = sel
            values[f"ecaps/{t}/{pr.index}/need"] = need

    def _verify(
        self, sol: KomoSolution, p: Array
    ) -> tuple[AttemptReport, dict[tuple[int, str], set[tuple[str, str]]], bool]:
        """Replay the solution in the collision world: the report, the collisions with
        unslotted obstacles, and whether a touch failed on a face and another is left for a
        re-solve to try."""
        cfg = self.config
        scene = self.ws.scene
        geo = self.cnlp.evaluate(sol.x, p)
        names = (self.crane, self.mobile)
        q = self.cnlp.joint_values(sol.x, self.task.start)
        poses = {eid: geo[f"element/{j}"] for j, eid in enumerate(self.task.elements)}
        grasps: dict[str, dict[str, Array]] = {}
        extra: list[str] = []

        def reject(wp: Waypoint, words: str) -> AttemptReport:
            return self._reject(sol, q, poses, grasps, wp, words)

        try:
            for wp in self.cnlp.waypoints:
                t = wp.t
                now = {
                    e
                    for j, e in enumerate(self.task.elements)
                    if self.skeleton_place[j] < t
                    or (self.shape.kind == "pose" and j < len(self.task.elements) - 1)
                }
                add = sorted(now - scene.placed - self.task.placed)
                scene.add_placed(add)
                extra += add
                held: dict[str, Held] = {}
                for pr in wp.present:
                    eid = self.task.elements[pr.index]
                    for agent in sorted(pr.touching):
                        T_tool = geo[f"tool/{agent}"][t - 1]
                        G = np.linalg.solve(T_tool, poses[eid][t - 1])
                        held[agent] = Held(eid, G)
                        grasps.setdefault(eid, {}).setdefault(agent, G)
                        gap = self.ws.meshes.point_distance(eid, poses[eid][t - 1], T_tool[:3, 3])
                        slung = agent == self.crane and self.holds[pr.index].sling
                        drop = self.ws.fleet.crane.sling_drop or 0.0
                        if slung and gap >= drop - cfg.nlp.touch_tolerance:
                            continue  # hanging from the sling, the hook above the element
                        if gap > cfg.nlp.touch_tolerance:
                            words = (
                                f"{agent}'s tool is {gap * 1e3:.1f} mm from the surface of "
                                f"{eid!r} it should touch"
                            )
                            retry = self._another_face(wp)
                            return reject(wp, words), {}, retry
                state = State({n: q[n][t] for n in names}, held)
                v = scene.check(state)
                if wp.action == "place" and wp.element >= 0:
                    eid = self.task.elements[wp.element]
                    err = self._fit_error(poses[eid][t - 1], self.data[wp.element].T_target)
                    if self.shape.kind == "seq" and err > cfg.nlp.fit_tolerance:
                        words = f"{eid!r} ends {err * 1e3:.2f} mm / mrad off its target"
                        return reject(wp, words), {}, False
                if not v.valid:
                    missing = self._missing(t, v.collisions)
                    report = self._reject(
                        sol, q, poses, grasps, wp, f"coal rejects it: {v.reason}", v
                    )
                    return report, missing, False
        finally:
            scene.remove_placed(extra)
        return (
            AttemptReport(
                True,
                "",
                q,
                poses,
                grasps,
                sol.cost,
                sol.status,
                sol.violation,
                sol.worst,
                slung=frozenset(
                    e for e, h in zip(self.task.elements, self.holds, strict=True) if h.sling
                )
                if self.shape.kind == "seq"
                else frozenset(),
            ),
            {},
            False,
        )

    def _reject(self, sol: KomoSolution, q, poses, grasps, wp, words: str, v=None) -> AttemptReport:
        eid = self.task.elements[wp.element] if wp.element >= 0 else None
        return AttemptReport(
            False,
            f"at {wp.action or 'waypoint'} (waypoint {wp.t}) {words}",
            q,
            poses,
            grasps,
            sol.cost,
            sol.status,
            sol.violation,
            sol.worst,
            wp.t,
            wp.action,
            eid,
            v.collisions if v is not None else (),
            v.limit_violations if v is not None else (),
        )

    def _missing(
        self, t: int, collisions: Sequence[Collision]
    ) -> dict[tuple[int, str], set[tuple[str, str]]]:
        """Pairs coal found colliding that the NLP did not carry, by (waypoint, slot group)."""
        out: dict[tuple[int, str], set[tuple[str, str]]] = {}
        names = {self.crane, self.mobile}
        for c in collisions:
            for mover, other in ((c.a, c.b), (c.b, c.a)):
                key: tuple[int, str] | None = None
                pair: tuple[str, str] = ("", "")
                if other.startswith(("element:", "keep-out:")):
                    if mover.startswith("held:"):
                        eid = mover[5:]
                        if eid in self.task.elements:
                            key = (t, f"element/{self.task.elements.index(eid)}")
                            pair = ("", other)
                    elif mover.split("/")[0] in names:
                        agent, shape = mover.split("/", 1)
                        key, pair = (t, agent), (shape, other)
                elif mover.startswith(f"{self.crane}/") and other.startswith(f"{self.mobile}/"):
                    key = (t, "robots")
                    pair = (mover.split("/", 1)[1], other.split("/", 1)[1])
                if key is not None and pair not in self._chosen.get(key, set()):
                    out.setdefault(key, set()).add(pair)
        return out

    def _another_face(self, wp: Waypoint) -> bool:
        """Rule out the face the touch at ``wp`` was made on; is another one left to try?"""
        name = f"touch/{wp.action}/{wp.element}"
        if name not in self._face_of:
            return False
        ruled_out = self._not_here.setdefault(name, set())
        ruled_out.add(self._face_of[name])
        wide = np.flatnonzero(self.data[wp.element].widths >= self.config.nlp.touch_min_width)
        return any(int(i) not in ruled_out for i in wide)

    @staticmethod
    def _fit_error(T: Array, T_target: Array) -> float:
        dp = float(np.linalg.norm(T[:3, 3] - T_target[:3, 3]))
        E = T[:3, :3].T @ T_target[:3, :3]
        angle = float(np.arccos(np.clip((np.trace(E) - 1) / 2, -1.0, 1.0)))
        return max(dp, angle)
