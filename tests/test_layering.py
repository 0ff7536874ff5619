"""The planner is a library: importing it loads none of the web stack or the other packages."""

from __future__ import annotations

import json
import subprocess
import sys


def test_planner_imports_no_web_modules() -> None:
    code = (
        "import json, sys, planner, planner.cli, planner.formats.load, planner.contacts;"
        "print(json.dumps(sorted(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = set(json.loads(out.stdout))
    for forbidden in (
        "fastapi",
        "sqlalchemy",
        "viser",
        "uvicorn",
        "starlette",
        "backend",
        "frontend",
    ):
        assert not any(m == forbidden or m.startswith(forbidden + ".") for m in loaded), forbidden
