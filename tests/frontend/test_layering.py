"""The frontend sits between the backend and the planner: it imports the planner, never the
backend (the review reads the service over its own API)."""

from __future__ import annotations

import json
import subprocess
import sys


def test_the_frontend_imports_no_backend() -> None:
    code = (
        "import json, sys, frontend.web, frontend.review, frontend.preview;"
        "print(json.dumps(sorted(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = set(json.loads(out.stdout.strip().splitlines()[-1]))
    assert not any(m == "backend" or m.startswith("backend.") for m in loaded)
    assert "planner" in loaded and "viser" in loaded
