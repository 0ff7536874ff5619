"""Every sample: counts, determinism, the file format, closed solids, contacts, the ground."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

import networkx as nx
import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.formats.schema import DesignSpec
from planner.samples import (
    SAMPLES,
    GeneratedDesign,
    SampleParameterError,
    bundle_bytes,
    generate,
    generate_bundle,
)

Reloaded = Callable[[str], dict[str, trimesh.Trimesh]]

COUNTS = {"pavilion": 376, "arch": 15, "wall": 40, "dome": 120, "vault": 49}
MASONRY = ["arch", "wall", "dome", "vault"]


def test_the_registry_holds_every_sample() -> None:
    assert set(SAMPLES) == set(COUNTS)
    for sample in SAMPLES.values():
        docs = sample.parameters()
        assert docs and all(d.doc and d.type in ("int", "float", "str") for d in docs)


@pytest.mark.parametrize("name", list(COUNTS))
def test_element_counts(name: str, designs: dict[str, GeneratedDesign]) -> None:
    design = designs[name]
    assert len(design.meshes) == len(design.spec["elements"]) == COUNTS[name]
    assert design.name == f"{name}-{COUNTS[name]}"


@pytest.mark.parametrize("name", MASONRY)
def test_generation_is_deterministic(name: str, designs: dict[str, GeneratedDesign]) -> None:
    again = generate(name)
    assert bundle_bytes(again.spec, again.meshes) == bundle_bytes(
        designs[name].spec, designs[name].meshes
    )


@pytest.mark.parametrize("name", list(COUNTS))
def test_design_json_follows_the_format(name: str, designs: dict[str, GeneratedDesign]) -> None:
    design = designs[name]
    spec = DesignSpec.model_validate(design.spec)
    assert spec.units == "m" and spec.up_axis == "z"
    assert all(e.pose is None and e.mesh == f"meshes/{e.id}.obj" for e in spec.elements)
    assert spec.structure.joint_model == ("connected" if name == "pavilion" else "dry")
    assert {e.material for e in spec.elements} == {spec.material}
    assert spec.metadata["generator"] == f"planner.samples.{name}"
    assert "parameters" in spec.metadata and "seed" in spec.metadata


@pytest.mark.parametrize("name", list(COUNTS))
def test_stock_area_lies_beside_the_design_inside_the_site(
    name: str, designs: dict[str, GeneratedDesign]
) -> None:
    design = designs[name]
    V = np.vstack([m.vertices for m in design.meshes.values()])
    lo, hi = V.min(axis=0), V.max(axis=0)
    site = design.spec["site"]
    assert site["ground_z"] == 0.0
    centre, size = np.array(site["stock_area"]["center"]), np.array(site["stock_area"]["size"])
    assert centre[2] == 0.0
    assert centre[0] - size[0] / 2 > hi[0]  # beside the footprint, not under it
    middle = (lo[:2] + hi[:2]) / 2
    corners = centre[:2] + np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]]) * size / 2
    assert np.linalg.norm(np.vstack([V[:, :2], corners]) - middle, axis=1).max() < site["radius"]


@pytest.mark.parametrize("name", list(COUNTS))
def test_every_element_is_a_closed_solid(name: str, reloaded: Reloaded) -> None:
    for mesh in reloaded(name).values():
        assert mesh.is_watertight and mesh.is_winding_consistent and mesh.is_volume
        assert mesh.volume > 0


@pytest.mark.parametrize("name", list(COUNTS))
def test_supports_stand_on_the_ground_and_nothing_else_touches_it(
    name: str,
    designs: dict[str, GeneratedDesign],
    reloaded: Reloaded,
    geometry: SimpleNamespace,
) -> None:
    meshes = reloaded(name)
    marked = geometry.supports(designs[name])
    assert marked
    for key, mesh in meshes.items():
        assert mesh.vertices[:, 2].min() >= 0.0
        down = geometry.ground_faces(mesh)
        if key in marked:
            assert np.all(mesh.face_normals[down, 2] < -0.999999)
            assert mesh.area_faces[down].sum() > 0.01
        else:
            assert mesh.vertices[:, 2].min() > 0.05


@pytest.mark.parametrize("name", MASONRY)
def test_masonry_contacts_connect_everything_without_overlaps(
    name: str,
    designs: dict[str, GeneratedDesign],
    reloaded: Reloaded,
    geometry: SimpleNamespace,
) -> None:
    meshes = reloaded(name)
    contacts = geometry.coplanar_contacts(meshes)
    assert min(contacts.values()) > 0.01
    g = geometry.graph(meshes, contacts)
    assert nx.is_connected(g)
    assert min(d for _, d in g.degree()) >= 1
    assert geometry.worst_overlap(meshes) < 1e-7
    grounded = geometry.supports(designs[name])
    assert all(any(n in grounded for n in nx.node_connected_component(g, k)) for k in meshes)


def test_unknown_and_bad_options_are_refused(tmp_path: Path) -> None:
    with pytest.raises(TypeError):
        generate("wall", colour="red")
    with pytest.raises(TypeError):
        generate("wall", courses=2.5)
    with pytest.raises(SampleParameterError) as err:
        generate("arch", voussoirs=1)
    assert err.value.field == "voussoirs"
    with pytest.raises(SampleParameterError) as err:
        generate("pavilion", feet=9)
    assert err.value.field == "feet"
    design = generate_bundle("wall", tmp_path / "w.zip", courses=2, blocks=3, block_length=1)
    assert (tmp_path / "w.zip").read_bytes() == bundle_bytes(design.spec, design.meshes)
    assert len(design.meshes) == 3 + 4


@settings(max_examples=12, deadline=None)
@given(
    name=st.sampled_from(MASONRY),
    count=st.integers(3, 9),
    other=st.integers(1, 6),
    size=st.floats(0.5, 4.0),
)
def test_masonry_invariants_hold_for_other_parameters(
    name: str, count: int, other: int, size: float, geometry: SimpleNamespace
) -> None:
    options = {
        "arch": {"voussoirs": count, "span": size},
        "wall": {"courses": other, "blocks": count, "block_length": size / 4},
        "dome": {"rings": other, "blocks_per_ring": count + 3, "radius": size},
        "vault": {"courses": count, "blocks": other, "span": size},
    }[name]
    design = generate(name, **options)
    meshes = design.meshes
    assert all(m.is_volume for m in meshes.values())
    g = geometry.graph(meshes, geometry.coplanar_contacts(meshes))
    assert nx.is_connected(g)
    assert geometry.worst_overlap(meshes) < 1e-7
