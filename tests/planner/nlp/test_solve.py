"""The host side of the construction NLPs: which pairs fill the slots, which planes they keep."""

from __future__ import annotations

import numpy as np

from planner.nlp.construction import CapsuleDef
from planner.nlp.instance import Polytope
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
