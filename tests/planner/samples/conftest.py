"""Shared fixtures of the sample tests: the default designs, once, and geometry checks.

The contact checks here are written from the meshes alone (shared triangles, coplanar
overlaps, solid intersections), independent of ``planner.contacts``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping
from pathlib import Path
from types import SimpleNamespace

import manifold3d
import networkx as nx
import numpy as np
import pytest
import shapely
import trimesh
from shapely.geometry import Polygon

from planner.samples import SAMPLES, GeneratedDesign, read_bundle, write_bundle

Meshes = Mapping[str, trimesh.Trimesh]


def _key(tri: np.ndarray) -> tuple[tuple[float, ...], ...]:
    """A triangle's vertices, rotated so the smallest comes first (orientation kept)."""
    pts = [tuple(p) for p in np.round(tri, 6) + 0.0]
    k = min(range(3), key=lambda j: pts[j])
    return tuple(pts[k:] + pts[:k])


def shared_faces(meshes: Meshes) -> dict[tuple[str, str], float]:
    """Pairs of elements having identical triangles with opposite orientation, and their area."""
    owners: dict[tuple[tuple[float, ...], ...], list[tuple[str, float]]] = {}
    for name, mesh in meshes.items():
        for tri, area in zip(mesh.triangles, mesh.area_faces, strict=True):
            owners.setdefault(_key(tri), []).append((name, float(area)))
    out: dict[tuple[str, str], float] = {}
    for key, owned in owners.items():
        flipped = _key(np.array([key[0], key[2], key[1]]))
        for (a, area), (b, _) in itertools.product(owned, owners.get(flipped, [])):
            if a < b:
                out[(a, b)] = out.get((a, b), 0.0) + area
    return out


def _boxes_touch(a: trimesh.Trimesh, b: trimesh.Trimesh, margin: float = 1e-6) -> bool:
    return bool(
        np.all(a.bounds[0] <= b.bounds[1] + margin) and np.all(b.bounds[0] <= a.bounds[1] + margin)
    )


def candidate_pairs(meshes: Meshes) -> list[tuple[str, str]]:
    """Element pairs whose bounding boxes touch."""
    return [
        (a, b)
        for a, b in itertools.combinations(sorted(meshes), 2)
        if _boxes_touch(meshes[a], meshes[b])
    ]


def coplanar_contacts(meshes: Meshes, tol: float = 1e-6) -> dict[tuple[str, str], float]:
    """Pairs with faces in one plane and opposite normals that overlap, and the overlap area."""
    out: dict[tuple[str, str], float] = {}
    for a, b in candidate_pairs(meshes):
        A, B = meshes[a], meshes[b]
        opposite = A.face_normals @ B.face_normals.T < -1 + 1e-9
        # distance of B's triangle corners from A's face planes: (fa, fb, 3)
        gap = (
            np.einsum("ik,jlk->ijl", A.face_normals, B.triangles)
            - np.einsum("ik,ik->i", A.face_normals, A.triangles[:, 0])[:, None, None]
        )
        area = 0.0
        for i, j in zip(*np.nonzero(opposite & (np.abs(gap).max(axis=2) < tol)), strict=True):
            n = A.face_normals[i]
            u = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
            u /= np.linalg.norm(u)
            v = np.cross(n, u)
            pa = Polygon(np.c_[A.triangles[i] @ u, A.triangles[i] @ v])
            pb = Polygon(np.c_[B.triangles[j] @ u, B.triangles[j] @ v])
            area += shapely.intersection(pa, pb).area
        if area > 0:
            out[(a, b)] = area
    return out


def solid(mesh: trimesh.Trimesh) -> manifold3d.Manifold:
    """The mesh as a manifold3d solid (fails loudly when the mesh is not a closed manifold)."""
    m = manifold3d.Manifold(
        manifold3d.Mesh(
            vert_properties=np.asarray(mesh.vertices, dtype=np.float32),
            tri_verts=np.asarray(mesh.faces, dtype=np.uint32),
        )
    )
    assert m.status() == manifold3d.Error.NoError
    return m


def worst_overlap(meshes: Meshes) -> float:
    """Largest intersection volume (m³) of any two elements."""
    solids = {k: solid(m) for k, m in meshes.items()}
    return max([(solids[a] ^ solids[b]).volume() for a, b in candidate_pairs(meshes)], default=0.0)


def graph(meshes: Meshes, pairs: Mapping[tuple[str, str], float]) -> nx.Graph:
    """The contact graph on all elements."""
    g = nx.Graph()
    g.add_nodes_from(meshes)
    g.add_edges_from(pairs)
    return g


def ground_faces(mesh: trimesh.Trimesh) -> np.ndarray:
    """Indices of the faces lying in z = 0."""
    return np.flatnonzero((mesh.triangles[:, :, 2] == 0.0).all(axis=1))


def supports(design: GeneratedDesign) -> set[str]:
    """Ids the design marks as standing on the ground."""
    return {e["id"] for e in design.spec["elements"] if e["support"]}


@pytest.fixture(scope="session")
def geometry() -> SimpleNamespace:
    """The geometry checks above, for the test modules."""
    return SimpleNamespace(
        shared_faces=shared_faces,
        coplanar_contacts=coplanar_contacts,
        candidate_pairs=candidate_pairs,
        worst_overlap=worst_overlap,
        solid=solid,
        graph=graph,
        ground_faces=ground_faces,
        supports=supports,
    )


@pytest.fixture(scope="session")
def designs() -> dict[str, GeneratedDesign]:
    """Every sample at its default parameters, generated once."""
    return {name: sample() for name, sample in SAMPLES.items()}


@pytest.fixture(scope="session")
def bundles(
    designs: dict[str, GeneratedDesign], tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Path]:
    """The default designs written as bundles."""
    folder = tmp_path_factory.mktemp("bundles")
    out = {}
    for name, design in designs.items():
        out[name] = folder / f"{design.name}.zip"
        write_bundle(out[name], design.spec, design.meshes)
    return out


@pytest.fixture(scope="session")
def reloaded(bundles: dict[str, Path]) -> Callable[[str], dict[str, trimesh.Trimesh]]:
    """The meshes of a default bundle as read back from its ZIP (rounded to 1e-6 m)."""
    cache: dict[str, dict[str, trimesh.Trimesh]] = {}

    def get(name: str) -> dict[str, trimesh.Trimesh]:
        if name not in cache:
            cache[name] = read_bundle(bundles[name])[1]
        return cache[name]

    return get
