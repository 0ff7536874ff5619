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
from design_files import Ifc, ifc_site
from ifcopenshell.api import root


def test_an_ifc_site_in_millimetres(tmp_path: Path) -> None:
    d = planner.load_design(ifc_site().write(tmp_path / "site.ifc"))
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
    d = planner.load_design(ifc_site("IFC2X3").write(tmp_path / "site.ifc"))
    assert len(d.elements) == 5


def test_ifc_bytes_without_a_name_and_bad_ifc(tmp_path: Path) -> None:
    data = ifc_site().write(tmp_path / "site.ifc").read_bytes()
    assert len(planner.load_design(data).elements) == 5
    with pytest.raises(DesignError, match="IFC file cannot be read"):
        planner.load_design(b"ISO-10303-21;\nHEADER;\nthis is not IFC", filename="x.ifc")
    empty = Ifc()
    root.create_entity(empty.m, ifc_class="IfcBeam", name="Nothing")
    with pytest.raises(DesignError, match="no building element with geometry"):
        planner.load_design(empty.write(tmp_path / "empty.ifc"))


def test_validate_says_what_was_merged_and_skipped(tmp_path: Path, capsys) -> None:
    from planner.cli import main

    path = ifc_site().write(tmp_path / "site.ifc")
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "(ifc)" in out and "elements   5" in out
    assert "merged IfcElementAssembly 'Unit A'" in out and "skipped 2 IFC element(s)" in out
