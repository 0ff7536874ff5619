"""The montage command line: validate, schema."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import SHARED_DESIGNS

from planner.cli import main


def test_validate_prints_the_figures(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(SHARED_DESIGNS / "wall_52")]) == 0
    out = capsys.readouterr().out
    assert "elements   52" in out and "supports 10" in out
    assert "1 component(s)" in out and "contacts   80" in out


def test_validate_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", "--json", str(SHARED_DESIGNS / "crossvault_184" / "design.glb")]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["valid"] and doc["summary"]["elements"] == 184
    assert doc["summary"]["contacts"] == 452 and doc["summary"]["components"] == 1


def test_validate_reports_errors_in_words(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(SHARED_DESIGNS / "timber_reciprocal_144")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("invalid: ") and "'b068'" in err and "support" in err
    assert "Traceback" not in err


def test_validate_with_supports_marked(capsys: pytest.CaptureFixture[str]) -> None:
    src = str(SHARED_DESIGNS / "timber_reciprocal_144" / "design.glb")
    assert main(["validate", src, "--support", "b068,b082", "--overlaps", "joints"]) == 0
    assert "elements   144" in capsys.readouterr().out


def test_validate_json_error(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    bad = tmp_path / "x.zip"
    bad.write_bytes(b"PK\x03\x04 broken")
    assert main(["validate", "--json", str(bad)]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert not doc["valid"] and doc["error"]["code"] == "zip-damaged"


def test_schema_is_a_json_schema(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["schema", "design"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["title"] == "montage.design/1"
    assert "elements" in schema["required"]
    assert "ElementSpec" in schema["$defs"]
    assert main(["schema", "robots"]) == 0
    robots = json.loads(capsys.readouterr().out)
    assert "travel" in robots["$defs"]["JointSpec"]["properties"]


def test_console_script_runs_without_a_traceback(tmp_path: Path) -> None:
    missing = tmp_path / "nothing.glb"
    proc = subprocess.run(
        [sys.executable, "-m", "planner.cli", "validate", str(missing)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 1 and "no such file" in proc.stderr and "Traceback" not in proc.stderr


def test_samples_regenerates_the_committed_bundle(tmp_path: Path) -> None:
    from helpers import REPO

    out = tmp_path / "arch.zip"
    assert main(["samples", "arch", "-o", str(out)]) == 0
    assert out.read_bytes() == (REPO / "samples" / "arch-15.zip").read_bytes()


def test_samples_bad_parameter(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["samples", "pavilion", "-o", str(tmp_path / "p.zip"), "-p", "segments=-5"]) == 2
    err = capsys.readouterr().err
    assert "bad parameter for pavilion" in err and "segments" in err
    assert main(["samples", "castle", "-o", str(tmp_path / "c.zip")]) == 2


@pytest.mark.slow
def test_ctrl_c_stops_a_plan_and_writes_what_was_placed(tmp_path: Path) -> None:
    """``montage plan`` interrupted (SIGINT, as Ctrl-C sends) once parts are placed: it stops
    within seconds, not at the end of the run, writes the partial plan (status
    ``cancelled``) and keeps the checkpoint for ``--resume``."""
    import signal
    import time

    from helpers import REPO, wait_for

    from planner.plan import Plan

    out = tmp_path / "plan.json"
    wall = str(REPO / "samples" / "wall-40.zip")
    proc = subprocess.Popen(
        [sys.executable, "-m", "planner.cli", "plan", wall, "--no-paths", "-o", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # A shell's background job (`.ci/run &`) starts with SIGINT ignored, which the child
        # would inherit: Ctrl-C is what this test sends, so it is the terminal's default here.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    ckpt = Path(f"{out}.ckpt")

    def a_part_is_placed() -> bool:
        assert proc.poll() is None, proc.communicate()
        return ckpt.exists() and '"subgoal_solved"' in ckpt.read_text()

    wait_for(a_part_is_placed, timeout=120, interval=0.2)
    proc.send_signal(signal.SIGINT)
    t_signal = time.monotonic()
    stdout, stderr = proc.communicate(timeout=60)
    assert time.monotonic() - t_signal < 15, "the run went on after Ctrl-C"
    assert "Traceback" not in stderr and "stopping" in stderr
    plan = Plan.from_json(out.read_bytes())
    assert plan.status == "cancelled"
    assert 1 <= len(plan.steps) < 40
    assert ckpt.exists() and f"wrote {out}" in stdout


@pytest.mark.slow
def test_plan_exit_codes_say_complete_partial_and_failed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """0 only when every part is placed, 3 for a partial plan, 4 for one that placed none;
    the words are the outcome's, with the diagnosis and what to change."""
    from planner.cli import PLAN_EXIT_CODES
    from tests.planner.conftest import write_frame

    runs = {}
    for name, fenced in (("open", False), ("fenced", True)):
        root = write_frame(tmp_path / name, fenced)
        out = tmp_path / f"{name}.json"
        runs[name] = main(["plan", str(root), "--no-paths", "--t-subgoal", "15", "-o", str(out)])
    printed = capsys.readouterr().out
    assert runs == {"open": 0, "fenced": 3}
    assert "complete — 3 of 3 placed" in printed and "partial — 2 of 3 placed" in printed
    assert "not placed: lintel was not placed: the place of lintel lies in the keep-out" in printed
    assert "change: Free its place" in printed and "succeeded" not in printed
    assert PLAN_EXIT_CODES["failed"] == 4 and len(set(PLAN_EXIT_CODES.values())) == 4


def test_plan_help_lists_the_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["plan", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "3 partial" in help_text and "4 failed" in help_text and "0 complete" in help_text
