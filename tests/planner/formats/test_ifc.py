"""IFC through ifcopenshell (planner/formats/ifc.py). The files are made here with
``ifcopenshell.api``, in millimetres as exports often are: a concrete slab marked as support, a
precast unit as an IfcElementAssembly (two beams and a plate, one rigid element), a wall whose
blocks are IfcBuildingElementPart's, an opening and a proxy without geometry (skipped)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import planner
from planner.errors import DesignError

pytest.importorskip("ifcopenshell")
from ifcopenshell.api import (
    aggregate,
    context,
    geometry,
    material,
    owner,
    project,
    pset,
    root,
    spatial,
    unit,
)
from ifcopenshell.util.shape_builder import ShapeBuilder

MM = 1000.0
Vec = tuple[float, float, float]


class Ifc:
    """A small IFC file in millimetres, built with ifcopenshell.api."""

    def __init__(self, schema: str = "IFC4") -> None:
        m = self.m = project.create_file(version=schema)
        if schema == "IFC2X3":  # IFC2X3 needs an owner on every entity
            import ifcopenshell.api.owner.settings as owners

            user = owner.add_person_and_organisation(
                m, person=owner.add_person(m), organisation=owner.add_organisation(m)
            )
            owner.add_application(m)
            # ifcopenshell asks these hooks for the owner; IFC4 files need none (None).
            owners.get_user = lambda ifc: next(iter(ifc.by_type("IfcPersonAndOrganization")), None)
            owners.get_application = lambda ifc: next(iter(ifc.by_type("IfcApplication")), None)
            del user
        root.create_entity(m, ifc_class="IfcProject", name="Test site")
        unit.assign_unit(m)  # no arguments: millimetres
        model = context.add_context(m, context_type="Model")
        self.body = context.add_context(
            m, context_type="Model", context_identifier="Body", target_view="MODEL_VIEW",
            parent=model,
        )  # fmt: skip
        site = root.create_entity(m, ifc_class="IfcSite", name="Site")
        aggregate.assign_object(m, relating_object=m.by_type("IfcProject")[0], products=[site])
        self.storey = root.create_entity(m, ifc_class="IfcBuildingStorey", name="Ground")
        aggregate.assign_object(m, relating_object=site, products=[self.storey])
        self.materials: dict[str, object] = {}

    def box(self, cls: str, name: str, lo: Vec, size: Vec, mat: str | None = None,
            contained: bool = True):  # fmt: skip
        """An element: a box of ``size`` (m) with its lower corner at ``lo`` (m)."""
        m = self.m
        e = root.create_entity(m, ifc_class=cls, name=name)
        sb = ShapeBuilder(m)
        profile = sb.rectangle(size=(size[0] * MM, size[1] * MM))
        rep = sb.get_representation(self.body, [sb.extrude(profile, magnitude=size[2] * MM)])
        geometry.assign_representation(m, product=e, representation=rep)
        M = np.eye(4)
        M[:3, 3] = lo
        geometry.edit_object_placement(m, product=e, matrix=M, is_si=True)
        if contained:
            spatial.assign_container(m, relating_structure=self.storey, products=[e])
        if mat:
            if mat not in self.materials:
                self.materials[mat] = material.add_material(m, name=mat)
            material.assign_material(m, products=[e], material=self.materials[mat])
        return e

    def props(self, e, **values: object) -> None:
        ps = pset.add_pset(self.m, product=e, name="Pset_Montage")
        pset.edit_pset(self.m, pset=ps, properties=values)

    def write(self, path: Path) -> Path:
        self.m.write(str(path))
        return path


def _site(schema: str = "IFC4") -> Ifc:
    f = Ifc(schema)
    slab = f.box("IfcSlab", "Slab", (0, 0, 0), (4.0, 2.0, 0.2), "Concrete C30/37")
    f.props(slab, IsSupport=True)
    # A precast unit: two beams on the slab and a plate across them, lifted as one.
    unit_ = root.create_entity(f.m, ifc_class="IfcElementAssembly", name="Unit A")
    spatial.assign_container(f.m, relating_structure=f.storey, products=[unit_])
    parts = [
        f.box("IfcBeam", "Beam 1", (0.2, 0.2, 0.2), (0.2, 1.6, 0.4), "Concrete C30/37", False),
        f.box("IfcBeam", "Beam 2", (1.4, 0.2, 0.2), (0.2, 1.6, 0.4), "Concrete C30/37", False),
        f.box("IfcPlate", "Plate", (0.2, 0.2, 0.6), (1.4, 1.6, 0.1), "Steel S355", False),
    ]
    aggregate.assign_object(f.m, relating_object=unit_, products=parts)
    f.props(unit_, Mass=1234.5)
    # A wall whose three blocks are its parts.
    wall = root.create_entity(f.m, ifc_class="IfcWall", name="Wall W1")
    spatial.assign_container(f.m, relating_structure=f.storey, products=[wall])
    blocks = [
        f.box("IfcBuildingElementPart", f"Block {k}", (2.5, 0.5, 0.2 + 0.5 * k), (1.0, 0.3, 0.5),
              "Brick", False)
        for k in range(3)
    ]  # fmt: skip
    aggregate.assign_object(f.m, relating_object=wall, products=blocks)
    root.create_entity(f.m, ifc_class="IfcBuildingElementProxy", name="Note")  # no geometry
    return f


def test_an_ifc_site_in_millimetres(tmp_path: Path) -> None:
    d = planner.load_design(_site().write(tmp_path / "site.ifc"))
    names = sorted(e.name for e in d.elements)
    assert names == ["Block 0", "Block 1", "Block 2", "Slab", "Unit A"]
    by = {e.name: e for e in d.elements}
    # Millimetres became metres: the slab is 4 × 2 × 0.2 m, in world coordinates.
    assert by["Slab"].volume == pytest.approx(1.6, rel=1e-6)
    lo, hi = by["Slab"].aabb_world
    assert np.allclose(lo, [0, 0, 0], atol=1e-6) and np.allclose(hi, [4, 2, 0.2], atol=1e-6)
    assert by["Slab"].mass == pytest.approx(1.6 * 2400, rel=1e-6)  # concrete
    assert by["Slab"].marked_support and d.supports == (by["Slab"].id,)
    # The assembly is one element: the parts' volumes together, its recorded weight.
    assert by["Unit A"].volume == pytest.approx(2 * 0.2 * 1.6 * 0.4 + 1.4 * 1.6 * 0.1, rel=1e-6)
    assert by["Unit A"].mass == pytest.approx(1234.5)
    assert by["Block 1"].mass == pytest.approx(0.15 * 1900, rel=1e-6)  # brick
    # Ids are GlobalIds (22 characters), names the IFC Names.
    assert all(len(e.id) == 22 for e in d.elements)
    name = {e.id: e.name for e in d.elements}
    pairs = {frozenset((name[c.a], name[c.b])) for c in d.contacts}
    assert frozenset(("Unit A", "Slab")) in pairs and frozenset(("Block 0", "Block 1")) in pairs
    words = " ".join(d.warnings)
    assert "merged IfcElementAssembly 'Unit A'" in words and "3 part(s) lifted as one" in words
    assert "IfcWall 'Wall W1': its 3 IfcBuildingElementPart(s) are the elements" in words
    assert "IfcBuildingElementProxy 'Note'" in words and "no body geometry" in words
    assert d.source_format == "ifc"


def test_ifc2x3_reads_too(tmp_path: Path) -> None:
    d = planner.load_design(_site("IFC2X3").write(tmp_path / "site.ifc"))
    assert len(d.elements) == 5


def test_ifc_bytes_without_a_name_and_bad_ifc(tmp_path: Path) -> None:
    data = _site().write(tmp_path / "site.ifc").read_bytes()
    assert len(planner.load_design(data).elements) == 5
    with pytest.raises(DesignError, match="IFC file cannot be read"):
        planner.load_design(b"ISO-10303-21;\nHEADER;\nthis is not IFC", filename="x.ifc")
    empty = Ifc()
    root.create_entity(empty.m, ifc_class="IfcBeam", name="Nothing")
    with pytest.raises(DesignError, match="no building element with geometry"):
        planner.load_design(empty.write(tmp_path / "empty.ifc"))


def test_validate_says_what_was_merged_and_skipped(tmp_path: Path, capsys) -> None:
    from planner.cli import main

    path = _site().write(tmp_path / "site.ifc")
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "(ifc)" in out and "elements   5" in out
    assert "merged IfcElementAssembly 'Unit A'" in out and "skipped 2 IFC element(s)" in out
