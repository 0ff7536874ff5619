"""The BUGA-like pavilion: its figures, 376 unique hollow cassettes, shared side faces, feet."""

from __future__ import annotations

import time
from collections.abc import Callable
from types import SimpleNamespace

import networkx as nx
import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import pdist

from planner.samples import GeneratedDesign, bundle_bytes, generate

Reloaded = Callable[[str], dict[str, trimesh.Trimesh]]

THICKNESS = 0.3


@pytest.fixture(scope="module")
def pavilion(designs: dict[str, GeneratedDesign]) -> GeneratedDesign:
    return designs["pavilion"]


@pytest.fixture(scope="module")
def meshes(reloaded: Reloaded) -> dict[str, trimesh.Trimesh]:
    out: dict[str, trimesh.Trimesh] = reloaded("pavilion")
    return out


@pytest.fixture(scope="module")
def neighbours(
    meshes: dict[str, trimesh.Trimesh], geometry: SimpleNamespace
) -> dict[tuple[str, str], float]:
    out: dict[tuple[str, str], float] = geometry.shared_faces(meshes)
    return out


def _shells(mesh: trimesh.Trimesh) -> list[trimesh.Trimesh]:
    parts = mesh.split(only_watertight=True)
    return sorted(parts, key=lambda p: -abs(p.volume))


def test_figures_match_the_buga_pavilion(
    pavilion: GeneratedDesign, meshes: dict[str, trimesh.Trimesh]
) -> None:
    V = np.vstack([m.vertices for m in meshes.values()])
    extent = np.ptp(V, axis=0)
    assert extent[0] == pytest.approx(30.0, rel=0.10)  # span
    assert extent[1] == pytest.approx(32.0, rel=0.10)  # across
    assert V[:, 2].max() == pytest.approx(7.0, rel=0.15)  # height
    solid = sum(_shells(m)[0].volume for m in meshes.values())  # the cassettes, cavities filled
    assert solid / THICKNESS == pytest.approx(600.0, rel=0.15)  # mid-surface area
    figures = pavilion.spec["metadata"]["figures"]
    assert figures["mid_surface_area_m2"] == pytest.approx(600.0, rel=0.01)
    assert figures["segments"] == 376
    assert pavilion.spec["structure"]["joint_model"] == "connected"
    assert {e["material"] for e in pavilion.spec["elements"]} == {"timber"}


def test_segments_are_hollow_closed_cassettes(
    meshes: dict[str, trimesh.Trimesh], geometry: SimpleNamespace
) -> None:
    for mesh in meshes.values():
        assert mesh.is_volume and len(mesh.faces) <= 120
        outer, inner = _shells(mesh)
        assert outer.volume > 0 > inner.volume  # the cavity's skin faces inwards
        assert mesh.volume == pytest.approx(outer.volume + inner.volume, rel=1e-9)
        cavity = trimesh.Trimesh(inner.vertices, inner.faces[:, ::-1])
        material = geometry.solid(outer) - geometry.solid(cavity)
        assert material.volume() == pytest.approx(mesh.volume, rel=1e-4)  # cavity inside


def test_segments_are_pairwise_non_congruent(meshes: dict[str, trimesh.Trimesh]) -> None:
    rows = []
    for mesh in meshes.values():
        moments = np.sort(np.linalg.eigvalsh(mesh.moment_inertia))
        edges = np.sort(mesh.edges_unique_length)
        rows.append(np.r_[mesh.volume, mesh.area, moments, edges[-3:]])
    D = np.array(rows)
    assert pdist(D / np.median(D, axis=0), "chebyshev").min() > 1e-3


def test_neighbours_share_side_faces_and_reach_the_ground(
    pavilion: GeneratedDesign,
    meshes: dict[str, trimesh.Trimesh],
    neighbours: dict[tuple[str, str], float],
    geometry: SimpleNamespace,
) -> None:
    g = geometry.graph(meshes, neighbours)
    assert nx.is_connected(g)
    assert min(d for _, d in g.degree()) >= 2
    assert len(neighbours) > 900
    assert min(neighbours.values()) > 1e-3
    grounded = geometry.supports(pavilion)
    assert 3 <= len(grounded) <= 60
    feet = nx.number_connected_components(g.subgraph(grounded))
    assert feet == 3
    for key in grounded:
        assert len(geometry.ground_faces(meshes[key])) >= 2


def test_no_segments_interpenetrate(
    meshes: dict[str, trimesh.Trimesh], geometry: SimpleNamespace
) -> None:
    assert geometry.worst_overlap(meshes) < 1e-7


def test_cells_are_mostly_five_to_seven_sided(
    meshes: dict[str, trimesh.Trimesh], neighbours: dict[tuple[str, str], float]
) -> None:
    shared_triangles: dict[str, float] = {}
    for (a, b), _ in neighbours.items():
        shared_triangles[a] = shared_triangles.get(a, 0) + 1
        shared_triangles[b] = shared_triangles.get(b, 0) + 1
    degree = {k: len(m.faces) // 8 for k, m in meshes.items()}  # 8 triangles per corner
    interior = [k for k in meshes if shared_triangles.get(k, 0) == degree[k]]
    assert len(interior) > 250
    sides = np.array([degree[k] for k in interior])
    assert np.mean((sides >= 5) & (sides <= 7)) > 0.8


def test_generation_is_deterministic_fast_and_small(pavilion: GeneratedDesign) -> None:
    start = time.perf_counter()
    again = generate("pavilion")
    assert time.perf_counter() - start < 20.0
    data = bundle_bytes(again.spec, again.meshes)
    assert data == bundle_bytes(pavilion.spec, pavilion.meshes)
    assert len(data) < 3_000_000


def test_scaled_segments_shrink_about_their_centroids(
    pavilion: GeneratedDesign, geometry: SimpleNamespace
) -> None:
    scaled = generate("pavilion", scale=0.8)
    assert list(scaled.meshes) == list(pavilion.meshes)
    for key, mesh in scaled.meshes.items():
        full = pavilion.meshes[key]
        assert mesh.volume == pytest.approx(0.8**3 * full.volume, rel=1e-9)
        np.testing.assert_allclose(mesh.center_mass, full.center_mass, atol=1e-9)
    assert geometry.shared_faces(scaled.meshes) == {}
    assert geometry.worst_overlap(scaled.meshes) == 0.0


@settings(max_examples=3, deadline=None)
@given(
    segments=st.integers(60, 250),
    seed=st.integers(0, 2**31 - 1),
    feet=st.integers(3, 7),
    thickness=st.floats(0.25, 0.4),
)
def test_other_pavilions_keep_the_invariants(
    segments: int, seed: int, feet: int, thickness: float, geometry: SimpleNamespace
) -> None:
    design = generate("pavilion", segments=segments, seed=seed, feet=feet, thickness=thickness)
    meshes = design.meshes
    assert len(meshes) == segments
    assert all(m.is_volume for m in meshes.values())
    g = geometry.graph(meshes, geometry.shared_faces(meshes))
    assert nx.is_connected(g)
    grounded = geometry.supports(design)
    assert nx.number_connected_components(g.subgraph(grounded)) == feet
    for key, mesh in meshes.items():
        if key in grounded:
            assert len(geometry.ground_faces(mesh)) >= 2
        else:
            assert mesh.vertices[:, 2].min() > 0.05
    assert geometry.worst_overlap(meshes) < 1e-7
