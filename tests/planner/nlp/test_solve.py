"""The host side of the construction NLPs: which pairs fill the slots, which planes they keep."""

from __future__ import annotations

import numpy as np

from planner.nlp.construction import CapsuleDef, NlpShape
from planner.nlp.instance import Polytope, separating_guess
from planner.nlp.solve import _nearest_pairs, _select, facing_planes


def _box_polytope(name: str, lo: np.ndarray, hi: np.ndarray) -> Polytope:
    n = np.vstack([np.eye(3), -np.eye(3)])
    d = np.concatenate([hi, -lo])
    V = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    return Polytope(name, np.hstack([n, d[:, None]]), V, np.stack([lo, hi]))


def _world(rng: np.random.Generator) -> tuple[list[CapsuleDef], np.ndarray, list[Polytope]]:
    caps = [
        CapsuleDef(
            "r", f"s{i}", 0, np.zeros(3), np.zeros(3), float(rng.uniform(0.05, 0.2)), False, True
        )
        for i in range(5)
    ]
    a = rng.uniform(-1.5, 1.5, (5, 3))
    ends = np.stack([a, a + rng.normal(0, 0.3, (5, 3))], axis=1)
    pool = []
    for k in range(12):
        c = rng.uniform(-2.5, 2.5, 3)
        h = rng.uniform(0.1, 0.5, 3)
        pool.append(_box_polytope(f"element:o{k}", c - h, c + h))
    return caps, ends, pool


def _bound(a: np.ndarray, b: np.ndarray, planes: np.ndarray) -> float:
    return max(min(n @ a - d, n @ b - d) for n, d in zip(planes[:, :3], planes[:, 3], strict=True))


def test_the_nearest_pairs_are_those_of_brute_force() -> None:
    rng = np.random.default_rng(7)
    for _ in range(50):
        caps, ends, pool = _world(rng)
        forced = {(caps[0].shape, pool[-1].name)}
        radius, count = 0.6, 6
        lo = (ends.min(axis=1) - [[c.radius] for c in caps]).min(axis=0) - radius
        hi = (ends.max(axis=1) + [[c.radius] for c in caps]).max(axis=0) + radius
        want = []
        for ob in pool:
            inside = np.all(ob.box[0] <= hi) and np.all(ob.box[1] >= lo)
            for i, c in enumerate(caps):
                if (c.shape, ob.name) in forced:
                    want.append((-np.inf, i, ob.name))
                elif inside:
                    gap = _bound(ends[i, 0], ends[i, 1], ob.planes) - c.radius
                    if gap <= radius:
                        want.append((gap, i, ob.name))
        want.sort()
        got = _nearest_pairs(caps, ends, pool, radius, count, forced)
        assert [(i, ob.name) for i, ob in got] == [(i, n) for _, i, n in want[:count]]
        assert (0, pool[-1].name) == (got[0][0], got[0][1].name)  # forced first


def test_selected_obstacles_are_the_nearest_boxes() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        _, _, pool = _world(rng)
        boxes = [np.sort(rng.uniform(-1, 1, (2, 3)), axis=0) for _ in range(2)]
        got = _select(boxes, pool, 0.8, 3, {pool[0].name})
        gaps = {
            ob.name: min(
                float(np.linalg.norm(np.maximum(0, np.maximum(b[0] - ob.box[1], ob.box[0] - b[1]))))
                for b in boxes
            )
            for ob in pool
        }
        want = sorted(
            (-1.0 if n == pool[0].name else g, n)
            for n, g in gaps.items()
            if g <= 0.8 or n == pool[0].name
        )
        assert [ob.name for ob in got] == [n for _, n in want[:3]]


def test_facing_planes_keep_the_distance_bound_below_the_exact_one() -> None:
    rng = np.random.default_rng(5)
    ob = _box_polytope("element:o", np.array([-0.5, -0.5, -0.5]), np.array([0.5, 0.5, 0.5]))
    for _ in range(200):
        ends = rng.uniform(-3, 3, (2, 3))
        full = _bound(ends[0], ends[1], ob.planes)
        for count in (1, 3, 6):
            kept = facing_planes(ob.planes, ends, count)
            assert len(kept) == count
            # The kept planes are those the segment is farthest in front of, so the bound over
            # them equals the full one; fewer planes can never raise it.
            assert _bound(ends[0], ends[1], kept) == full


def _shape(slots: int) -> NlpShape:
    return NlpShape("seq", 1, 8, 6, 3, slots, 1, 1)


def _gaps(plane: np.ndarray, element: np.ndarray, obstacle: np.ndarray) -> tuple[float, float]:
    """How far the element's vertices lie on the plane's positive side, the obstacle's on
    its negative side (both > 0 when the plane separates them)."""
    w, c = plane[:3], plane[3]
    return float((element @ w - c).min()), float((c - obstacle @ w).min())


def test_the_separating_guess_separates_a_long_element_lying_beside_a_block() -> None:
    # A beam 6 m long 0.1 m beside a 1 m block: the plane halfway between the centroids
    # cuts the beam (the first guess did so); the block's face separates them.
    block = _box_polytope("element:b", np.zeros(3), np.ones(3))
    beam = _box_polytope("element:beam", np.array([-3.0, 1.1, 0.0]), np.array([3.0, 1.3, 1.0]))
    plane = separating_guess(beam.vertices, [block], _shape(1))[:, 0]
    assert np.linalg.norm(plane[:3]) <= 1.0 + 1e-12
    assert min(_gaps(plane, beam.vertices, block.vertices)) >= 0.05 - 1e-9
    w = beam.vertices.mean(axis=0) - block.vertices.mean(axis=0)
    w /= np.linalg.norm(w)
    midway = np.append(w, w @ (beam.vertices.mean(axis=0) + block.vertices.mean(axis=0)) / 2)
    assert min(_gaps(midway, beam.vertices, block.vertices)) < 0


def test_the_separating_guess_separates_disjoint_boxes() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        lo = rng.uniform(-1, 1, 3)
        hi = lo + rng.uniform(0.1, 2, 3)
        axis, gap = rng.integers(3), rng.uniform(0.01, 0.5)
        olo = rng.uniform(-1, 1, 3)
        ohi = olo + rng.uniform(0.1, 2, 3)
        shift = np.zeros(3)
        shift[axis] = hi[axis] + gap - olo[axis]
        obstacles = [_box_polytope("element:o", lo, hi)]
        element = _box_polytope("element:e", olo + shift, ohi + shift).vertices
        # The element's own face normals offered as well (an axis-aligned box's).
        planes = separating_guess(element, obstacles, _shape(2), np.vstack([np.eye(3), -np.eye(3)]))
        assert min(_gaps(planes[:, 0], element, obstacles[0].vertices)) >= gap / 2 - 1e-9
        assert np.allclose(planes[:, 1], [0, 0, 1, 0])  # the empty slot: a plane held still
