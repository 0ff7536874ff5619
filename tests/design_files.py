"""Design files in the formats of other tools, made with those tools' own libraries for the
tests: IFC through ``ifcopenshell.api`` (in millimetres, as exports often are), COMPAS
assemblies through ``compas_assembly``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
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


def ifc_site(schema: str = "IFC4", hollow: bool = True, unit: bool = True) -> Ifc:
    """A slab (support, concrete), a precast unit of two beams and a plate (an
    IfcElementAssembly), a wall of three brick IfcBuildingElementPart blocks, a proxy without
    geometry. ``hollow``: the unit's beams stand apart under its plate (a table); else they
    fill the plate's footprint (a solid unit). ``unit``: False leaves the precast unit out."""
    f = Ifc(schema)
    slab = f.box("IfcSlab", "Slab", (0, 0, 0), (4.0, 2.0, 0.2), "Concrete C30/37")
    f.props(slab, IsSupport=True)
    if unit:
        # A precast unit: two beams on the slab and a plate across them, lifted as one.
        w = 0.2 if hollow else 0.7
        unit_ = root.create_entity(f.m, ifc_class="IfcElementAssembly", name="Unit A")
        spatial.assign_container(f.m, relating_structure=f.storey, products=[unit_])
        parts = [
            f.box("IfcBeam", "Beam 1", (0.2, 0.2, 0.2), (w, 1.6, 0.4), "Concrete C30/37", False),
            f.box(
                "IfcBeam", "Beam 2", (1.6 - w, 0.2, 0.2), (w, 1.6, 0.4), "Concrete C30/37", False
            ),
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


def compas_assembly_json(design: Any, interfaces: bool = True) -> bytes:
    """A loaded design as a compas_assembly Assembly's JSON, written by compas: world meshes,
    supports, and the design's own interfaces on the graph's edges (node keys 0, 1, ... must
    be the element ids)."""
    import compas
    from compas.geometry import Point
    from compas_assembly.datastructures import Assembly, Block, Interface

    from planner.geometry import apply

    a = Assembly(name=design.name)
    for n, e in enumerate(design.elements):
        assert e.id == str(n), "the element ids must be 0, 1, ... as COMPAS node keys"
        V = apply(e.T_world_element, e.vertices)
        block = Block.from_vertices_and_faces(V.tolist(), e.faces.tolist())
        a.add_block(block, is_support=e.marked_support, name=e.name)
    if interfaces:
        for c in design.contacts:
            found = [
                Interface(points=[Point(*p) for p in i.polygon], size=i.area) for i in c.interfaces
            ]
            a.graph.add_edge(int(c.a), int(c.b), interfaces=found)
    return str(compas.json_dumps(a)).encode()
