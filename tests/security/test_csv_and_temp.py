"""Findings 13 and 14 against a live server: the sequence CSV escapes cells a spreadsheet would
run as formulas, and temporary copies a killed server left behind are cleaned on start."""

from __future__ import annotations

import csv
import io
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from frontend_helpers import LiveApp, PlanWriter, make_step, settings_for
from helpers import box, bundle

FORMULAS = ['=HYPERLINK("http://evil.example","x")', "+1+2", "-3+4", "@SUM(1)", "\tA", "\rB"]


def test_sequence_csv_cells_do_not_start_formulas(tmp_path: Path) -> None:
    from backend.schemas.designs import DesignOptions

    with LiveApp(settings_for(tmp_path, executor="none")) as app:
        state = app.app.state.montage
        ids = [f"p{i}" for i in range(len(FORMULAS))]
        meshes = {
            eid: box((0.3, 0.3, 0.3), (0.0, 0.0, 0.15 + 0.3 * i)) for i, eid in enumerate(ids)
        }
        elements = [
            {"id": f, "mesh": f"meshes/{e}.obj"} for e, f in zip(ids, FORMULAS, strict=True)
        ]
        # Stored through the service: the ids only need to reach a plan.
        design = state.designs.upload(
            state.local_account_id, bundle(meshes, elements), "f.zip", DesignOptions()
        )
        with app.client() as c:
            job = c.post("/api/jobs", json={"design_id": design.id, "params": {}}).json()["id"]
            writer = PlanWriter(app, job)
            writer.solve(*(make_step(i, f, needs_support=True) for i, f in enumerate(FORMULAS)))
            writer.finish(len(FORMULAS))
            r = c.get(f"/api/jobs/{job}/plan/sequence.csv")
    assert r.status_code == 200, r.text
    rows = list(csv.DictReader(io.StringIO(r.text, newline="")))
    expected = ["'" + f.replace("\r", " ") for f in FORMULAS]
    assert [row["element"] for row in rows] == expected
    for row in rows:
        for key, cell in row.items():
            assert not cell.startswith(("=", "+", "@", "\t", "\r")), (key, cell)
            if cell.startswith("-"):
                float(cell)  # a negative number (ψ) stays a number
    assert rows[0]["support_parts"] == "'" + FORMULAS[0]


def _stale(name: str, lock: bool, age: float) -> Path:
    folder = Path(tempfile.gettempdir()) / name
    folder.mkdir(exist_ok=True)
    (folder / "design.zip").write_bytes(b"a copy left by a killed server")
    if lock:
        (folder / ".owner.lock").touch()
    old = time.time() - age
    os.utime(folder, (old, old))
    return folder


def test_temporary_copies_are_cleaned_on_start(tmp_path: Path) -> None:
    tag = f"{os.getpid()}-{time.monotonic_ns()}"
    old = _stale(f"montage-job1-{tag}-old", lock=False, age=7200)
    dead = _stale(f"montage-job2-{tag}-dead", lock=True, age=0)
    # A job that still runs in another process holds its lock; a folder being set up has none
    # yet but is new: both stay.
    live = _stale(f"montage-job3-{tag}-live", lock=True, age=0)
    new = _stale(f"montage-job4-{tag}-new", lock=False, age=0)
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import fcntl, os, sys, time; fd = os.open(sys.argv[1], os.O_RDWR); "
            "fcntl.flock(fd, fcntl.LOCK_EX); print('held', flush=True); time.sleep(120)",
            str(live / ".owner.lock"),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        with LiveApp(settings_for(tmp_path, executor="none")):
            assert not old.exists() and not dead.exists()
            assert live.exists() and new.exists()
    finally:
        holder.kill()
        holder.wait()
        for folder in (old, dead, live, new):
            shutil.rmtree(folder, ignore_errors=True)
