"""A file's own contact list (planner/formats/contact_list.py): compared, listed, or used."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest
from helpers import SHARED_DESIGNS, box, obj_bytes

from planner import load_design
from planner.cli import main
from planner.errors import SchemaError

#: Two pairs of the wall that touch (and that its file lists), and one that does not.
LISTED = ("0", "10")
DISTANT = ("0", "51")


def _wall(tmp_path: Path, edit: Any) -> Path:
    """A copy of wall_52 whose elements.json ``contacts`` went through ``edit``."""
    root = tmp_path / "wall"
    shutil.copytree(SHARED_DESIGNS / "wall_52", root)
    (root / "design.glb").unlink()
    doc = json.loads((root / "elements.json").read_text())
    doc["contacts"] = edit(doc["contacts"])
    (root / "elements.json").write_text(json.dumps(doc))
    return root


def _edited(contacts: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One touching pair left out of the list, one distant pair added."""
    kept = [c for c in contacts if (c["a"], c["b"]) != LISTED]
    assert len(kept) == len(contacts) - 1
    return [*kept, {"a": DISTANT[0], "b": DISTANT[1]}]


def test_the_list_is_compared_with_the_geometry(tmp_path: Path) -> None:
    design = load_design(_wall(tmp_path, _edited))
    check = design.contact_list
    assert check is not None and check.used == "geometry" and not check.agrees
    assert (check.listed, check.found) == (80, 80)
    assert check.only_in_file == (DISTANT,) and check.only_in_geometry == (LISTED,)
    assert len(design.contacts) == 80  # the graph is the geometry's
    (warning,) = [w for w in design.warnings if "the file lists" in w]
    assert "1 listed pairs not found ('0'–'51')" in warning
    assert "1 found pairs not listed ('0'–'10')" in warning and 'contacts="file"' in warning
    summary = design.summary()["contact_list"]
    assert summary["only_in_file"] == [list(DISTANT)] and summary["agrees"] is False


def test_validate_lists_the_disagreements(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["validate", str(_wall(tmp_path, _edited))]) == 0
    out = capsys.readouterr().out
    assert "file list  80 contacts, the geometry finds 80; the graph is the geometry's" in out
    assert "listed, not found (1): '0'–'51'" in out
    assert "found, not listed (1): '0'–'10'" in out
    assert "tolerances plane 10 mm, angle 6.0°" in out and "overlap 12 mm" in out


def test_an_agreeing_list_is_one_line(capsys: pytest.CaptureFixture) -> None:
    assert main(["validate", str(SHARED_DESIGNS / "wall_52")]) == 0
    out = capsys.readouterr().out
    assert "file list  80 contacts: the geometry finds the same pairs" in out


def test_the_files_list_can_be_the_graph(tmp_path: Path) -> None:
    design = load_design(_wall(tmp_path, _edited), contacts="file")
    check = design.contact_list
    assert check is not None and check.used == "file"
    pairs = {(c.a, c.b) for c in design.contacts}
    assert len(pairs) == 79 and LISTED not in pairs and DISTANT not in pairs
    assert check.left_out == (DISTANT,) and check.loosened == ()
    assert any("left out of the contact graph: '0'–'51'" in w for w in design.warnings)
    assert any("not in the file's contact list" in w and "'0'–'10'" in w for w in design.warnings)


def _gapped(tmp_path: Path, gap: float) -> Path:
    """Two blocks ``gap`` apart, in the elements.json layout, listed as a contact."""
    root = tmp_path / f"gap{gap}"
    (root / "meshes").mkdir(parents=True)
    meshes = {"a": box((1, 1, 1), (0, 0, 0.5)), "b": box((1, 1, 1), (0.2, 0, 1.5 + gap))}
    for k, m in meshes.items():
        (root / "meshes" / f"{k}.obj").write_bytes(obj_bytes(m))
    doc = {
        "design": "gap",
        "elements": [
            {"id": "a", "mesh": "meshes/a.obj", "is_support": True},
            {"id": "b", "mesh": "meshes/b.obj", "is_support": False},
        ],
        "contacts": [{"a": "a", "b": "b"}],
    }
    (root / "elements.json").write_text(json.dumps(doc))
    return root


def test_a_listed_pair_is_found_at_looser_tolerances(tmp_path: Path) -> None:
    """Faces 2 cm apart: no contact at the 1 cm plane tolerance, one at three times it when
    the file lists the pair; 5 cm apart, none even so."""
    src = _gapped(tmp_path, 0.02)
    geometric = load_design(src)
    assert geometric.contacts == ()
    assert geometric.contact_list is not None
    assert geometric.contact_list.only_in_file == (("a", "b"),)
    listed = load_design(src, contacts="file")
    (c,) = listed.contacts
    assert c.area == pytest.approx(0.8) and c.interfaces[0].gap == pytest.approx(0.02)
    assert listed.contact_list is not None and listed.contact_list.loosened == (("a", "b"),)
    assert any("found only at looser tolerances (×3)" in w for w in listed.warnings)
    far = load_design(_gapped(tmp_path, 0.05), contacts="file")
    assert far.contacts == ()
    assert far.contact_list is not None and far.contact_list.left_out == (("a", "b"),)


def test_contacts_from_the_file_need_a_list(make_bundle, stack) -> None:
    with pytest.raises(SchemaError) as err:
        load_design(make_bundle(stack), contacts="file")
    assert err.value.code == "contact-list-missing" and err.value.field == "contacts"
    with pytest.raises(SchemaError) as err:
        load_design(make_bundle(stack), contacts="mesh")
    assert err.value.code == "contacts-source-unknown"


def test_a_list_naming_an_unknown_element_is_refused(tmp_path: Path) -> None:
    src = _wall(tmp_path, lambda cs: [*cs, {"a": "0", "b": "nope"}])
    with pytest.raises(SchemaError) as err:
        load_design(src)
    assert err.value.code == "contact-unknown-element" and err.value.element == "nope"
    assert err.value.field == "contacts[80]"
