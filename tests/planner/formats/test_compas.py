"""COMPAS assemblies (planner/formats/compas_json.py): the shared wall and cross vault were
compas_assembly examples; here they are written back as compas_assembly Assemblies, with
compas_assembly itself, and the loaded design must equal the shared one: ids, poses, volumes,
supports and contacts. A compas_model Model and dirty files as well."""

from __future__ import annotations

import json
from pathlib import Path

import compas
import numpy as np
import pytest
from helpers import SHARED_DESIGNS

import planner
from planner.design import Design
from planner.errors import DesignError
from planner.geometry import apply

compas_assembly = pytest.importorskip("compas_assembly")
from compas.geometry import Point  # noqa: E402
from compas_assembly.datastructures import Assembly, Block, Interface  # noqa: E402


def _assembly(design: Design, interfaces: bool = True) -> Assembly:
    """The design as a compas_assembly Assembly: world meshes, supports, and the design's own
    interfaces on the graph's edges (node keys are the element ids 0, 1, ...)."""
    a = Assembly(name=design.name)
    for n, e in enumerate(design.elements):
        assert e.id == str(n)
        V = apply(e.T_world_element, e.vertices)
        block = Block.from_vertices_and_faces(V.tolist(), e.faces.tolist())
        a.add_block(block, is_support=e.marked_support, name=e.name)
    if interfaces:
        for c in design.contacts:
            found = [
                Interface(points=[Point(*p) for p in i.polygon], size=i.area) for i in c.interfaces
            ]
            a.graph.add_edge(int(c.a), int(c.b), interfaces=found)
    return a


def _world(e) -> np.ndarray:
    V = apply(e.T_world_element, e.vertices)
    return V[np.lexsort(np.round(V, 6).T)]


def _same(loaded: Design, shared: Design) -> None:
    assert [e.id for e in loaded.elements] == [e.id for e in shared.elements]
    for a, b in zip(loaded.elements, shared.elements, strict=True):
        assert a.volume == pytest.approx(b.volume, rel=1e-6), a.id
        assert a.mass == pytest.approx(b.mass, rel=1e-6), a.id
        # The frame's origin is the volume centroid in both; its axes are derived from the
        # inertia here and from the vertices' PCA there, so the pose is compared where it
        # puts the element: its origin and every vertex in the world.
        assert np.allclose(a.T_world_element[:3, 3], b.T_world_element[:3, 3], atol=1e-6), a.id
        assert np.allclose(_world(a), _world(b), atol=1e-6), a.id
        assert a.marked_support == b.marked_support, a.id
    assert loaded.supports == shared.supports
    assert {(c.a, c.b) for c in loaded.contacts} == {(c.a, c.b) for c in shared.contacts}
    assert loaded.contact_list is not None and loaded.contact_list.agrees
    assert loaded.source_format == "compas"


@pytest.mark.parametrize(
    "name", ["wall_52", pytest.param("crossvault_184", marks=pytest.mark.slow)]
)
def test_a_compas_assembly_of_a_shared_design_loads_as_the_shared_design(
    tmp_path: Path, name: str
) -> None:
    shared = planner.load_design(SHARED_DESIGNS / name)
    path = tmp_path / f"{name}.json"
    compas.json_dump(_assembly(shared), str(path))
    assert json.loads(path.read_text())["dtype"] == "compas_assembly.datastructures/Assembly"
    loaded = planner.load_design(path)
    _same(loaded, shared)
    # The same bytes uploaded, without a file name.
    again = planner.load_design(path.read_bytes())
    assert again.content_hash == loaded.content_hash and len(again.contacts) == len(shared.contacts)
    # The file's own list as the contact graph.
    listed = planner.load_design(path, contacts="file")
    assert {(c.a, c.b) for c in listed.contacts} == {(c.a, c.b) for c in shared.contacts}


@pytest.mark.slow
def test_interfaces_compas_assembly_computes_are_the_contacts(tmp_path: Path) -> None:
    """compas_assembly's own interface search on the wall finds the shared wall's 80 pairs."""
    from compas_assembly.algorithms import assembly_interfaces

    shared = planner.load_design(SHARED_DESIGNS / "wall_52")
    a = _assembly(shared, interfaces=False)
    assembly_interfaces(a, amin=1e-2)
    path = tmp_path / "wall.json"
    compas.json_dump(a, str(path))
    _same(planner.load_design(path), shared)


def test_a_compas_model_with_meshes(tmp_path: Path) -> None:
    """compas_model's JSON: elements by guid with their geometry, a graph of contacts."""
    from compas.datastructures import Mesh
    from compas.geometry import Box, Frame, Transformation, Translation

    def element(guid: str, z: float, support: bool) -> dict[str, object]:
        mesh = Mesh.from_shape(Box(1.0, 1.0, 0.5, frame=Frame([0, 0, 0.25], [1, 0, 0], [0, 1, 0])))
        move = Translation.from_vector([0, 0, z])
        return {
            "dtype": "tests/BlockElement",
            "guid": guid,
            "data": {
                "geometry": compas.json_loads(compas.json_dumps(mesh)).__jsondump__(),
                "transformation": Transformation.from_matrix(move.matrix).__jsondump__(),
                "is_support": support,
                "name": f"block {guid}",
            },
        }

    doc = {
        "dtype": "compas_model.models/Model",
        "data": {
            "elements": {"g0": element("g0", 0.0, True), "g1": element("g1", 0.5, False)},
            "graph": {"node": {"0": {"element": "g0"}, "1": {"element": "g1"}},
                      "edge": {"0": {"1": {"contacts": []}}}},
        },
    }  # fmt: skip
    path = tmp_path / "model.json"
    path.write_text(json.dumps(doc))
    d = planner.load_design(path)
    assert [e.id for e in d.elements] == ["0", "1"] and d.supports == ("0",)
    assert d.element("1").com_world[2] == pytest.approx(0.75)
    assert [(c.a, c.b) for c in d.contacts] == [("0", "1")]
    assert d.element("1").name == "block g1"


def _dirty(tmp_path: Path, edit) -> Path:
    shared = planner.load_design(SHARED_DESIGNS / "wall_52")
    doc = json.loads(compas.json_dumps(_assembly(shared)))
    edit(doc)
    path = tmp_path / "dirty.json"
    path.write_text(json.dumps(doc))
    return path


def _drop_block(doc: dict) -> None:
    doc["data"]["graph"]["data"]["node"]["7"]["block"] = None


def _bad_block(doc: dict) -> None:
    doc["data"]["graph"]["data"]["node"]["7"]["block"]["dtype"] = "nowhere/Thing"
    doc["data"]["graph"]["data"]["node"]["7"]["block"]["inheritance"] = []


def _extra_edge(doc: dict) -> None:
    doc["data"]["graph"]["data"]["edge"].setdefault("0", {})["51"] = {"interfaces": []}


@pytest.mark.parametrize(
    ("edit", "element", "words"),
    [(_drop_block, "7", "no block"), (_bad_block, "7", "cannot decode")],
)
def test_dirty_assemblies_name_the_element(tmp_path: Path, edit, element: str, words: str) -> None:
    with pytest.raises(DesignError, match=words) as err:
        planner.load_design(_dirty(tmp_path, edit))
    assert err.value.element == element and "graph.node.7" in (err.value.field or "")


def test_a_listed_pair_the_geometry_does_not_find_is_reported(tmp_path: Path) -> None:
    d = planner.load_design(_dirty(tmp_path, _extra_edge))
    assert d.contact_list is not None and not d.contact_list.agrees
    assert ("0", "51") in d.contact_list.only_in_file
