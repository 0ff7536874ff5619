"""One set of design parameters (planner/formats/params.py): the same names on the loader, the
command line and the elements.json file, and every default the loader chose listed under
``assumed``; on the real wall and crossvault, and on dirty copies of them."""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import REPO, SHARED_DESIGNS

import planner
from planner.cli import build_parser
from planner.contact_config import CONTACT_OPTIONS
from planner.errors import SchemaError
from planner.formats.params import TOLERANCE_FIELDS, DesignParams, flag, from_arguments

WALL = SHARED_DESIGNS / "wall_52"


def _flags(parser: argparse.ArgumentParser, command: str) -> dict[str, str]:
    """``dest → option string`` of a subcommand's flags."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {a.dest: a.option_strings[0] for a in sub.choices[command]._actions if a.option_strings}


def _backend_parser() -> argparse.ArgumentParser:
    from backend.cli import build_parser as backend_parser

    return backend_parser()


@pytest.mark.parametrize("command", ["validate", "plan", "verify", "submit"])
def test_every_parameter_is_a_flag_of_the_same_name(command: str) -> None:
    """validate, plan, verify and submit take every field of DesignParams, spelled as the
    field (verify loads the design again, and must load it as the plan did)."""
    parser = _backend_parser() if command == "submit" else build_parser()
    flags = _flags(parser, command)
    for name in DesignParams.model_fields:
        assert flags.get(name) == flag(name), (command, name)
    assert flag("ground_z") == "--ground-z" and flag("supports") == "--support"


def test_the_tolerances_are_the_contact_config() -> None:
    """The tolerance fields are exactly ContactConfig's: a new tolerance cannot be forgotten."""
    assert set(TOLERANCE_FIELDS) == set(CONTACT_OPTIONS)
    assert all(DesignParams.model_fields[n].description for n in DesignParams.model_fields)


def test_flags_to_loader_keywords() -> None:
    line = (
        "validate x --friction 0.5 --material stone --density 2000 --ground-z -0.1 "
        "--support 0,1 --support 7 --plane-tolerance 0.005 --overlaps joints"
    )
    args = build_parser().parse_args(line.split(" "))
    opts = from_arguments(args).load_options()
    assert opts == {
        "friction": 0.5,
        "material": "stone",
        "density": 2000.0,
        "supports": ("0", "1", "7"),
        "ground_z": -0.1,
        "up_axis": "auto",
        "overlaps": "joints",
        "contacts": "geometry",
        "plane_tolerance": 0.005,
    }
    bad = build_parser().parse_args(["validate", "x", "--friction", "3"])
    with pytest.raises(ValueError, match="--friction"):
        from_arguments(bad)


def _names(design: planner.Design) -> set[str]:
    return {a.parameter for a in design.assumed}


def test_the_wall_weighs_the_same_from_its_folder_and_its_glb() -> None:
    """The folder reads as stone, the GLB as timber: both say so under ``assumed``, and with
    the material set the two weigh the same."""
    folder = planner.load_design(WALL)
    glb = planner.load_design(WALL / "design.glb")
    assert {"material", "density", "friction", "ground_z"} <= _names(folder)
    assert {"material", "density", "friction", "ground_z", "up_axis"} <= _names(glb)
    assert abs(folder.total_mass - glb.total_mass) > 1000  # the silent 6.3 t against 1.1 t
    stone = planner.load_design(WALL / "design.glb", material="stone")
    assert stone.total_mass == pytest.approx(folder.total_mass, rel=1e-3)
    assert "material" not in _names(stone)
    given = planner.load_design(WALL, friction=0.7, ground_z=-0.1, density=2000.0)
    assert given.structure.friction == 0.7
    assert given.total_mass == pytest.approx(folder.total_mass * 2000 / 2500, rel=1e-6)
    assert _names(given) == set()


def _copy(tmp_path: Path, source: Path, **top: object) -> Path:
    """A copy of a shared design with top-level elements.json keys changed."""
    out = tmp_path / source.name
    shutil.copytree(source, out, ignore=shutil.ignore_patterns("design.glb"))
    doc = json.loads((out / "elements.json").read_text())
    doc.update(top)
    (out / "elements.json").write_text(json.dumps(doc))
    return out


def test_elements_json_reads_friction_density_and_material(tmp_path: Path) -> None:
    base = planner.load_design(WALL)
    d = planner.load_design(_copy(tmp_path, WALL, friction=0.72, material="brick"))
    assert d.structure.friction == 0.72
    assert d.total_mass == pytest.approx(base.total_mass * 1900 / 2500, rel=1e-6)
    assert not {"material", "friction"} & _names(d)
    # The caller's friction overrides the file's.
    assert (
        planner.load_design(
            _copy(tmp_path / "b", WALL, friction=0.72), friction=0.5
        ).structure.friction
        == 0.5
    )


@pytest.mark.parametrize(
    ("top", "field"),
    [
        ({"friction": -0.2}, "friction"),
        ({"friction": "rough"}, "friction"),
        ({"density": 0}, "elements.json.density"),
        ({"material": 7}, "elements.json.material"),
    ],
)
def test_bad_parameters_in_elements_json_name_the_field(
    tmp_path: Path, top: dict[str, object], field: str
) -> None:
    with pytest.raises(SchemaError) as err:
        planner.load_design(_copy(tmp_path, WALL, **top))
    assert field in (err.value.field or "")


def test_unknown_material_without_density_is_refused() -> None:
    with pytest.raises(SchemaError, match="no known density") as err:
        planner.load_design(WALL, material="unobtainium")
    assert err.value.field == "material"
    d = planner.load_design(WALL, material="unobtainium", density=1000.0)
    assert d.elements[0].material == "unobtainium"


def test_a_design_json_that_states_them_assumes_nothing_of_them() -> None:
    d = planner.load_design(REPO / "samples" / "wall-40.zip")
    assert not {"material", "friction", "up_axis", "ground_z"} & _names(d)


@pytest.mark.slow
def test_validate_prints_what_it_assumed() -> None:
    """``montage validate --json`` lists the assumptions; the flags take them away."""

    def run(*extra: str) -> dict[str, object]:
        out = subprocess.run(
            [
                sys.executable,
                "-m",
                "planner.cli",
                "validate",
                str(WALL / "design.glb"),
                "--json",
                *extra,
            ],
            capture_output=True,
            text=True,
            check=True,
            cwd=REPO,
        )
        return json.loads(out.stdout)["summary"]

    plain = run()
    assert {a["parameter"] for a in plain["assumed"]} >= {"material", "friction", "up_axis"}
    given = run("--material", "stone", "--friction", "0.7", "--up-axis", "z", "--ground-z", "-0.1")
    assert {a["parameter"] for a in given["assumed"]} == {"density"}
    assert given["friction"] == 0.7
