"""``montage report`` and ``montage export`` (the parser of ``planner.report.cli``) in process."""

from __future__ import annotations

import argparse
import csv
import json
import shutil
from pathlib import Path

import pygltflib
import pytest

from planner.export import CSV_COLUMNS
from planner.plan import Plan
from planner.report.cli import add_commands


def montage(*argv: str) -> int:
    """Run one of the commands as ``montage`` would."""
    parser = argparse.ArgumentParser(prog="montage")
    add_commands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(list(argv))
    code: int = args.func(args)
    return code


@pytest.fixture(scope="module")
def plan_file(tower_plan: Plan, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tower's plan as a file."""
    path = tmp_path_factory.mktemp("cli") / "tower.plan.json"
    path.write_text(tower_plan.to_json())
    return path


def test_report_html(plan_file: Path, tower_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.html"
    assert montage("report", str(plan_file), "--design", str(tower_dir), "-o", str(out)) == 0
    assert "Construction plan: tower" in out.read_text()


def test_report_finds_the_design_in_the_parameters(
    tower_plan: Plan, tower_dir: Path, tmp_path: Path
) -> None:
    params = {**tower_plan.parameters, "design": str(tower_dir)}
    plan = tmp_path / "p.json"
    plan.write_text(tower_plan.model_copy(update={"parameters": params}).to_json())
    assert montage("report", str(plan), "-o", str(tmp_path / "r.html")) == 0


def test_report_refusals(
    plan_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert montage("report", str(plan_file), "-o", str(tmp_path / "r.pdf")) == 1
    assert "--design" in capsys.readouterr().err
    assert montage("report", str(plan_file), "--design", "x", "-o", str(tmp_path / "r.txt")) == 2
    (tmp_path / "bad.json").write_text('{"format": "montage.plan/1"}')
    assert montage("report", str(tmp_path / "bad.json"), "-o", str(tmp_path / "r.pdf")) == 1
    assert "not a montage.plan/1 file" in capsys.readouterr().err


def test_a_plan_of_another_design_is_refused(
    plan_file: Path, tower_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = Path(shutil.copytree(tower_dir, tmp_path / "other"))
    doc = json.loads((other / "design.json").read_text())
    (other / "design.json").write_text(json.dumps({**doc, "name": "other tower"}))
    out = tmp_path / "x.glb"
    assert montage("export", str(plan_file), "--design", str(other), "-o", str(out)) == 1
    assert "another design" in capsys.readouterr().err and not out.exists()


def test_export_each_format(
    plan_file: Path, tower_plan: Plan, tower_dir: Path, tmp_path: Path
) -> None:
    design = ["--design", str(tower_dir)]
    assert (
        montage(
            "export", str(plan_file), *design, "--format", "gltf", "-o", str(tmp_path / "a.gltf")
        )
        == 0
    )
    assert pygltflib.GLTF2().load(str(tmp_path / "a.gltf")).animations
    assert montage("export", str(plan_file), "-o", str(tmp_path / "s.csv")) == 0
    rows = list(csv.reader((tmp_path / "s.csv").open()))
    assert rows[0] == CSV_COLUMNS
    assert [r[1] for r in rows[1:]] == [s.element for s in tower_plan.steps]
    assert montage("export", str(plan_file), "--format", "json", "-o", str(tmp_path / "p")) == 0
    assert Plan.from_json((tmp_path / "p").read_text()) == tower_plan
    assert montage("export", str(plan_file), "-o", str(tmp_path / "x.obj")) == 2
