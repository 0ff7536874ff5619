"""The collision world against brute-force coal on random scenes; touching is not colliding."""

from __future__ import annotations

import itertools

import coal
import numpy as np
import pytest
from helpers import box

import planner
from planner.config import SceneConfig
from planner.geometry import apply
from planner.hull import hull_of
from planner.robots import load_fleet
from planner.scene import Held, Scene, State


@pytest.fixture
def blocks(make_bundle):
    """Two courses of 1 m blocks (a 3 x 2 base, three on top), a keep-out box, a stock area."""
    meshes = {}
    for i, j in itertools.product(range(3), range(2)):
        meshes[f"b{i}{j}"] = box((1, 1, 1), (i, j, 0.5))
    for i in range(3):
        meshes[f"t{i}"] = box((1, 1, 1), (i, 0.5, 1.5))
    site = {
        "ground_z": 0.0,
        "stock_area": {"center": [7.0, 0.5, 0.0], "size": [2.0, 2.0]},
        "keep_out": [{"name": "shed", "min": [-3.0, 3.0, 0.0], "max": [-1.0, 5.0, 2.5]}],
    }
    path = make_bundle(meshes, support={k for k in meshes if k.startswith("b")}, site=site)
    return planner.load_design(path)


def _brute(scene: Scene, state: State, tol: SceneConfig) -> set[frozenset[str]]:
    """Every colliding pair, from fresh coal objects and the pair rules written out again."""
    fleet, design = scene.fleet, scene.design
    objs: list[tuple[str, coal.CollisionObject, str, object]] = []
    tools = {}
    for r in fleet.robots:
        q = state.q.get(r.name, r.home)
        for s, T in zip(r.shapes, r.shape_poses(q), strict=True):
            geom = _geometry(s)
            objs.append((f"{r.name}/{s.name}", coal.CollisionObject(geom, _tf(T)), "robot", (r, s)))
        tools[r.name] = r.tool_pose(q)
    held_by: dict[str, list] = {}
    for name, h in state.held.items():
        held_by.setdefault(h.element, []).append((fleet.robot(name), h))
    for eid, holders in held_by.items():
        r, h = holders[0]
        objs.append(
            (
                f"held:{eid}",
                _element_obj(scene, eid, tools[r.name] @ h.T_tool_element),
                "held",
                [x for x, _ in holders],
            )
        )
    statics = [
        (f"element:{e}", _element_obj(scene, e, design.element(e).T_world_element))
        for e in scene.placed
    ]
    for k in design.site.keep_out:
        lo, hi = np.array(k.min), np.array(k.max)
        T = np.eye(4)
        T[:3, 3] = (lo + hi) / 2
        statics.append((f"keep-out:{k.name}", coal.CollisionObject(coal.Box(*(hi - lo)), _tf(T))))
    ground = coal.CollisionObject(
        coal.Halfspace(np.array([0, 0, 1.0]), design.site.ground_z), coal.Transform3s()
    )
    hits: set[frozenset[str]] = set()

    def tol_of(kind: str) -> float:
        return tol.element_tolerance if kind == "held" else tol.penetration_tolerance

    def hit(a, b, t) -> bool:
        req = coal.CollisionRequest()
        req.security_margin = -t
        res = coal.CollisionResult()
        coal.collide(a, b, req, res)
        return res.isCollision()

    at_target = {
        name
        for name, o, kind, _ in objs
        if kind == "held"
        and np.allclose(_pose(o), design.element(name[5:]).T_world_element, atol=1e-4, rtol=0)
    }
    for name, o, kind, info in objs:
        for sname, so in statics:
            if kind == "held" and sname == f"element:{name[5:]}":
                continue
            if name in at_target and sname.startswith("element:"):
                continue
            t = tol_of(kind)
            if kind == "robot" and info[1].name in info[0].tool_shapes and sname[:8] == "element:":
                t = min(t, tol.grasp_tolerance)  # a tool backs off a placed part by the grasp's
            if hit(o, so, t):
                hits.add(frozenset((name, sname)))
        ground_ok = kind == "robot" and frozenset((info[1].name, "@ground")) in info[0].allowed
        if not ground_ok and hit(o, ground, tol_of(kind)):
            hits.add(frozenset((name, "@ground")))
    for (na, oa, ka, ia), (nb, ob, kb, ib) in itertools.combinations(objs, 2):
        if ka == "robot" and kb == "robot":
            (ra, sa), (rb, sb) = ia, ib
            if ra is rb and (sa.link == sb.link or frozenset((sa.name, sb.name)) in ra.allowed):
                continue
            t = tol.penetration_tolerance
        elif ka == "held" and kb == "held":
            t = tol.element_tolerance
        else:
            (r, s), holders = (ia, ib) if ka == "robot" else (ib, ia)
            # A tool touches the element in hand (its own or the other's, at a handover) but
            # goes no deeper into it than the grasp tolerance.
            t = tol.grasp_tolerance if s.name in r.tool_shapes else tol.penetration_tolerance
        if hit(oa, ob, t):
            hits.add(frozenset((na, nb)))
    return hits


def _geometry(s) -> coal.CollisionGeometry:
    if s.kind == "box":
        return coal.Box(*s.dims)
    if s.kind == "sphere":
        return coal.Sphere(s.dims[0])
    if s.kind == "capsule":
        return coal.Capsule(s.dims[0], s.dims[1])
    return coal.Cylinder(s.dims[0], s.dims[1])


def _pose(o: coal.CollisionObject) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = o.getRotation()
    T[:3, 3] = o.getTranslation()
    return T


def _tf(T):
    return coal.Transform3s(T[:3, :3].copy(), T[:3, 3].copy())


def _element_obj(scene: Scene, eid: str, T) -> coal.CollisionObject:
    h = hull_of(scene.design.element(eid))
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(h.faces), len(h.vertices))
    bvh.addVertices(h.vertices)
    bvh.addTriangles(h.faces)
    bvh.endModel()
    bvh.buildConvexRepresentation(False)
    return coal.CollisionObject(bvh.convex, _tf(T))


def _random_state(scene: Scene, rng: np.random.Generator) -> State:
    """Robots near the blocks (so collisions happen), sometimes holding elements."""
    q = {}
    for r in scene.fleet.robots:
        lo, hi = r.lower.copy(), r.upper.copy()
        lo[:2] = np.maximum(lo[:2], [-2.0, -2.0])
        hi[:2] = np.minimum(hi[:2], [4.0, 3.0])
        if r.role == "crane":
            hi[2] = min(hi[2], 3.5)
        q[r.name] = rng.uniform(lo, hi)
    held = {}
    free = sorted(set(scene.hulls) - scene.placed)
    for r in scene.fleet.robots:
        if free and rng.random() < 0.6:
            eid = free[int(rng.integers(len(free)))]
            T = np.eye(4)
            T[:3, 3] = r.approach * -0.5 + rng.normal(scale=0.1, size=3)
            held[r.name] = Held(eid, T)
    if len(held) == 2 and rng.random() < 0.5:  # a handover: both hold the same element
        held["mobile"] = Held(held["crane"].element, held["mobile"].T_tool_element)
    if held and rng.random() < 0.3:  # an element being placed: held at its target
        name, h = next(iter(held.items()))
        T_tool = scene.fleet.robot(name).tool_pose(q[name])
        T_target = scene.design.element(h.element).T_world_element
        held[name] = Held(h.element, np.linalg.inv(T_tool) @ T_target)
    return State(q, held)


def test_answers_agree_with_brute_force_coal(blocks) -> None:
    fleet = load_fleet(blocks)
    cfg = SceneConfig()
    scene = Scene(blocks, fleet, cfg)
    rng = np.random.default_rng(0)
    ids = sorted(scene.hulls)
    n_hits = n_valid = 0
    for trial in range(150):
        scene.sync(rng.choice(ids, size=int(rng.integers(0, len(ids))), replace=False))
        state = _random_state(scene, rng)
        v = scene.check(state)
        got = {frozenset((c.a, c.b)) for c in v.collisions}
        want = _brute(scene, state, cfg)
        assert got == want, (
            f"trial {trial}: scene {sorted(map(sorted, got))} vs {sorted(map(sorted, want))}"
        )
        assert v.valid == (not want and not v.limit_violations)
        assert scene.check(state, stop_at_first=True).valid == v.valid
        n_hits += bool(want)
        n_valid += not want
    assert n_hits > 20 and n_valid >= 5  # the random scenes exercised both answers


def test_a_whole_motion_is_checked_as_its_states_one_by_one(blocks) -> None:
    """``Scene.first_invalid`` (all states of a motion at once, the sampler's motion
    validator) names the same first invalid state as :meth:`Scene.check` state by state, and
    gives each single state the same answer."""
    fleet = load_fleet(blocks)
    scene = Scene(blocks, fleet, SceneConfig())
    rng = np.random.default_rng(3)
    ids = sorted(scene.hulls)
    seen = {"valid": 0, "invalid": 0, "one element held": 0}
    for trial in range(120):
        scene.sync(rng.choice(ids, size=int(rng.integers(0, len(ids))), replace=False))
        a, b = _random_state(scene, rng), _random_state(scene, rng)
        t = np.linspace(0.0, 1.0, 15)[:, None] * (1.0 if trial % 2 else 0.05)  # long, short
        moving = [r.name for r in fleet.robots if rng.random() < 0.8] or ["crane"]
        q = {n: (1 - t) * a.q[n] + t * b.q[n] for n in moving}
        states = [State({n: q[n][i] for n in moving}, a.held) for i in range(len(t))]
        valid = [scene.check(st, stop_at_first=True).valid for st in states]
        want = valid.index(False) if False in valid else -1
        assert scene.first_invalid(q, a.held) == want, f"trial {trial}"
        for i in rng.choice(len(t), size=3, replace=False):
            one = {n: q[n][i : i + 1] for n in moving}
            assert (scene.first_invalid(one, a.held) == -1) == valid[i], f"trial {trial}, {i}"
        seen["valid" if want == -1 else "invalid"] += 1
        seen["one element held"] += len({h.element for h in a.held.values()}) == 1
    assert min(seen.values()) >= 10, seen


def test_distance_agrees_with_brute_force(blocks) -> None:
    fleet = load_fleet(blocks)
    scene = Scene(blocks, fleet)
    scene.add_placed(sorted(scene.hulls))
    rng = np.random.default_rng(1)
    placed = {e: _element_obj(scene, e, blocks.element(e).T_world_element) for e in scene.placed}
    for _ in range(25):
        q = {r.name: rng.uniform(r.lower, r.upper) for r in fleet.robots}
        d = scene.distance(State(q))
        best = np.inf
        for r in fleet.robots:
            for s, T in zip(r.shapes, r.shape_poses(q[r.name]), strict=True):
                o = coal.CollisionObject(_geometry(s), _tf(T))
                for obj in placed.values():
                    res = coal.DistanceResult()
                    coal.distance(o, obj, coal.DistanceRequest(), res)
                    best = min(best, res.min_distance)
        # The scene's minimum also covers robot–robot, self and ground pairs: never larger.
        assert d.distance <= best + 1e-9
        if d.b.startswith("element:"):
            assert d.distance == pytest.approx(best, abs=1e-9)


def test_touching_is_not_colliding(blocks) -> None:
    scene = Scene(blocks, load_fleet(blocks))
    scene.add_placed(sorted(scene.hulls))
    for e in blocks.elements:
        assert scene.element_check(e.id, e.T_world_element).valid, e.id
    T = blocks.element("t1").T_world_element.copy()
    T[2, 3] -= 0.002  # 2 mm into the course below: within the 5 mm tolerance
    assert scene.element_check("t1", T).valid
    T[2, 3] -= 0.02
    v = scene.element_check("t1", T)
    assert not v.valid and "element:b10" in v.reason


def test_an_element_against_the_site_alone_and_against_chosen_hulls(blocks) -> None:
    scene = Scene(blocks, load_fleet(blocks))  # nothing placed: these queries ignore it
    T = blocks.element("t1").T_world_element.copy()
    T[2, 3] -= 0.02  # into the course below, not near the ground
    assert scene.element_site_check("t1", T).valid
    assert scene.hull_hits("t1", T, ["b00", "b10", "b11", "t0"]) == ["b10", "b11"]
    T[2, 3] -= 1.0  # through the course into the ground
    v = scene.element_site_check("t1", T)
    assert not v.valid and "ground" in v.reason
    T = blocks.element("t1").T_world_element.copy()
    T[0, 3] -= 1.0  # into t0, resting on b00 and b01 as t0 does
    assert scene.hull_hits("t1", T, ["b00", "b01"]) == []
    assert scene.hull_hits("t1", T, ["t0"]) == ["t0"]
    T[:3, 3] = [-2.0, 4.0, 1.0]  # in the shed
    v = scene.element_site_check("t1", T)
    assert not v.valid and "keep-out:shed" in v.reason


def test_incremental_equals_fresh(blocks) -> None:
    fleet = load_fleet(blocks)
    grown = Scene(blocks, fleet)
    rng = np.random.default_rng(2)
    ids = sorted(grown.hulls)
    for k in range(1, len(ids) + 1):
        grown.add_placed([ids[k - 1]])
        if k % 3 == 0:
            grown.remove_placed([ids[0]])
            grown.add_placed([ids[0]])
        fresh = Scene(blocks, fleet)
        fresh.add_placed(ids[:k])
        assert grown.placed == fresh.placed
        for _ in range(10):
            s = _random_state(grown, rng)
            s = State(s.q)
            a = {frozenset((c.a, c.b)) for c in grown.check(s).collisions}
            b = {frozenset((c.a, c.b)) for c in fresh.check(s).collisions}
            assert a == b


def test_segment_checks_every_step(blocks) -> None:
    fleet = load_fleet(blocks)
    scene = Scene(blocks, fleet)
    scene.add_placed(sorted(scene.hulls))
    qa = fleet.home()
    qb = {k: v.copy() for k, v in qa.items()}
    qb["crane"][:3] = [1.0, 0.5, 1.0]  # the hook down into the top course
    seg = scene.segment(State(qa), State(qb), 0.05)
    assert not seg.valid and seg.validity is not None and seg.t_invalid is not None
    assert "crane/" in seg.validity.reason
    # The state just before the first invalid one is valid, and the returned one is not.
    q_bad = seg.q_invalid
    assert q_bad is not None and not scene.check(State(q_bad)).valid
    qc = {k: v.copy() for k, v in qa.items()}
    qc["crane"][:3] = [5.0, 0.5, 4.0]
    ok = scene.segment(State(qa), State(qc), 0.05)
    assert ok.valid and ok.n_checked >= int(np.max(np.abs(qc["crane"] - qa["crane"])) / 0.05)


def test_held_element_moves_with_the_tool(blocks) -> None:
    fleet = load_fleet(blocks)
    scene = Scene(blocks, fleet)
    scene.add_placed([e.id for e in blocks.elements if e.id != "t2"])
    crane = fleet.crane
    q = crane.home.copy()
    target = blocks.element("t2").T_world_element
    q[:3] = target[:3, 3] + [0, 0, 0.5]  # hook on top of the element at its target
    T_tool_element = np.linalg.inv(crane.tool_pose(q)) @ target
    held = {"crane": Held("t2", T_tool_element)}
    assert scene.check(State({"crane": q}, held)).valid
    q_low = q.copy()
    q_low[2] -= 0.3
    v = scene.check(State({"crane": q_low}, held))
    assert not v.valid and any(c.a == "held:t2" for c in v.collisions)
    corners = apply(crane.tool_pose(q_low) @ T_tool_element, scene.hulls["t2"].vertices)
    assert corners[:, 2].min() < 1.0  # it is inside the course below


def test_a_hull_face_across_an_opening_offers_nothing_to_touch() -> None:
    """A tray (a bottom plate and four walls, open on top): its hull's top face spans air, so
    it gets no width and no tool is offered it; the bottom, a real plate, keeps its width."""
    from types import SimpleNamespace

    import trimesh

    parts = [
        box((1.0, 1.0, 0.05), (0, 0, 0.025)),
        box((0.05, 1.0, 0.3), (-0.475, 0, 0.2)),
        box((0.05, 1.0, 0.3), (0.475, 0, 0.2)),
        box((0.9, 0.05, 0.3), (0, -0.475, 0.2)),
        box((0.9, 0.05, 0.3), (0, 0.475, 0.2)),
    ]
    tray = trimesh.util.concatenate(parts)
    h = hull_of(
        SimpleNamespace(vertices=tray.vertices, faces=tray.faces, T_world_element=np.eye(4))
    )  # type: ignore[arg-type]
    top = int(np.argmax(h.planes[:, 2]))
    bottom = int(np.argmin(h.planes[:, 2]))
    assert h.planes[top, 2] == pytest.approx(1.0) and h.widths[top] == 0.0
    assert h.planes[bottom, 2] == pytest.approx(-1.0) and h.widths[bottom] > 0.4
    closed = box((1.0, 1.0, 0.35), (0, 0, 0.175))
    h = hull_of(
        SimpleNamespace(vertices=closed.vertices, faces=closed.faces, T_world_element=np.eye(4))
    )  # type: ignore[arg-type]
    assert np.all(h.widths > 0.2)  # every face of a closed box is solid


def test_support_planes_contain_the_hull_and_separate_a_mast_beside_a_sloped_side() -> None:
    """A prism whose long sides slope (a trapezoid section) and a tall vertical segment beside
    it, reaching under the ground (a telescopic mast): no face plane has both of the segment's
    ends outside, so the face-plane bound says "penetrating"; the world-axis supporting plane
    beside the prism separates them, and it cuts nothing off the hull."""
    from types import SimpleNamespace

    import trimesh

    from planner.nlp.instance import nlp_planes

    section = [(-0.5, 0.0), (0.5, 0.0), (0.2, 0.6), (-0.2, 0.6)]  # x, z: sides slope inwards
    V = np.array([(x, y, z) for x, z in section for y in (-0.5, 0.5)])
    mesh = trimesh.Trimesh(V, process=True).convex_hull
    h = hull_of(
        SimpleNamespace(vertices=mesh.vertices, faces=mesh.faces, T_world_element=np.eye(4))  # type: ignore[arg-type]
    )
    assert len(h.support) and np.all(mesh.vertices @ h.support[:, :3].T <= h.support[:, 3] + 1e-12)
    # Faces already along world axes (the bottom, the ends at y = ±0.5) are not repeated.
    assert not any(np.allclose(s[:3], [0, 0, -1]) or abs(s[1]) > 0.99 for s in h.support)
    a, b = np.array([0.7, 0.0, -5.0]), np.array([0.7, 0.0, 2.5])

    def bound(P: np.ndarray) -> float:
        return float(np.max(np.minimum(P[:, :3] @ a - P[:, 3], P[:, :3] @ b - P[:, 3])))

    assert bound(h.planes) < 0.0  # faces alone cannot tell the mast from a collision
    planes, widths = nlp_planes(h)
    assert bound(planes) == pytest.approx(0.2)  # x = 0.7 against the hull's x ≤ 0.5
    assert np.all(widths[len(h.planes) :] == 0.0)  # nothing there to touch
    few, _ = nlp_planes(h, len(h.planes) + 1)  # the slots left decide how many fit
    assert len(few) == len(h.planes) + 1 and np.allclose(few[-1], h.support[0])
