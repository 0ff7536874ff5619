"""The layers: ``backend → frontend → planner`` and ``backend → planner``, never back.

The planner is a library: none of its modules loads the web stack (FastAPI, Starlette,
uvicorn), the database (SQLAlchemy), the 3D review (viser) or the two packages above it. The
frontend reads the service over its own API: none of its modules loads the backend.

Every module is found by walking the package's folder (a module added tomorrow is checked
without being listed here) and checked twice:

* statically, every ``import`` statement of its source, those inside functions and under
  ``TYPE_CHECKING`` too (a lazy import breaks the layering as much as a top-level one);
* at run time, all of a package's modules imported one after the other in one fresh
  interpreter, with an import hook that records, when a forbidden module is first asked for,
  the chain of modules whose code asked for it. That names the culprit even when the forbidden
  import happens deep inside a third-party package, and whichever of our modules happened to
  be imported first (a plain look at ``sys.modules`` after importing everything would not).
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from helpers import REPO

#: Package -> the top-level modules none of its modules may load.
FORBIDDEN: dict[str, tuple[str, ...]] = {
    "planner": ("fastapi", "sqlalchemy", "viser", "uvicorn", "starlette", "backend", "frontend"),
    "frontend": ("backend",),
}
#: Package -> what importing all of it must load (the probe imported the real thing).
EXPECTED: dict[str, tuple[str, ...]] = {"planner": ("numpy",), "frontend": ("planner", "viser")}


def modules(root: Path, package: str) -> dict[str, Path]:
    """Every module of ``package`` under ``root``, by dotted name -> its source file."""
    found = {}
    for path in sorted((root / package).rglob("*.py")):
        # A folder without __init__.py is a namespace package: its modules count too.
        parts = path.relative_to(root).with_suffix("").parts
        found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def imported_names(name: str, path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import statement of module ``name`` at ``path``."""
    tree = ast.parse(path.read_text(), str(path))
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            parent = package[: len(package) - node.level + 1] if node.level else []
            out.append((node.lineno, ".".join([*parent, *([node.module] if node.module else [])])))
    return out


def static_violations(root: Path, package: str, forbidden: tuple[str, ...]) -> list[str]:
    """``file:line: import name`` of each import of a forbidden module in ``package``."""
    return [
        f"{path.relative_to(root)}:{line}: import {target}"
        for name, path in modules(root, package).items()
        for line, target in imported_names(name, path)
        if target.partition(".")[0] in forbidden
    ]


#: Run in a fresh interpreter: argv[1] is a JSON list of module names, argv[2] one of forbidden
#: top-level names. Imports the modules in turn and prints a JSON report: for each forbidden
#: module loaded, the chain of importers that first asked for it ("mod" for a module's own
#: code, "mod.f()" for a lazy import in a function); the modules that failed to import; where
#: our packages were loaded from; the top-level names loaded.
_PROBE = r"""
import importlib, json, sys, traceback

names, forbidden = json.loads(sys.argv[1]), set(json.loads(sys.argv[2]))
ours = {n.partition(".")[0] for n in names}
chains = {}

class Recorder:
    def find_spec(self, fullname, path=None, target=None):
        top = fullname.partition(".")[0]
        if top in forbidden and top not in chains:
            chain, frame = [], sys._getframe(1)
            while frame is not None:
                mod = frame.f_globals.get("__name__", "?")
                if not mod.startswith(("importlib", "_frozen_importlib")):
                    code = frame.f_code.co_name
                    where = mod if code == "<module>" else f"{mod}.{code}()"
                    if not chain or chain[-1] != where:
                        chain.append(where)
                frame = frame.f_back
            chain.reverse()
            first = next((i for i, w in enumerate(chain) if w.partition(".")[0] in ours), 0)
            chains[top] = [*chain[first:], fullname]
        return None

sys.meta_path.insert(0, Recorder())
errors = {}
for name in names:
    try:
        importlib.import_module(name)
    except BaseException:
        errors[name] = traceback.format_exc(limit=-3)
print(json.dumps({
    "chains": chains,
    "errors": errors,
    "files": {top: getattr(sys.modules.get(top), "__file__", None) for top in ours},
    "loaded": sorted({m.partition(".")[0] for m in sys.modules}),
}))
"""


def probe(root: Path, names: list[str], forbidden: tuple[str, ...]) -> dict[str, Any]:
    """Import ``names`` from ``root`` in a fresh interpreter: the :data:`_PROBE` report."""
    path = os.pathsep.join(p for p in (str(root), os.environ.get("PYTHONPATH")) if p)
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, json.dumps(names), json.dumps(forbidden)],
        capture_output=True,
        text=True,
        cwd=root,
        env={**os.environ, "PYTHONPATH": path},
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    report: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return report


def runtime_violations(report: dict[str, Any]) -> list[str]:
    """A line per forbidden module loaded, with the importers that asked for it."""
    return [f"{top}: loaded by {' -> '.join(chain)}" for top, chain in report["chains"].items()]


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_module_imports_a_layer_above_in_its_source(package: str) -> None:
    assert len(modules(REPO, package)) > 1
    bad = static_violations(REPO, package, FORBIDDEN[package])
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_importing_every_module_loads_no_layer_above(package: str) -> None:
    # ``python -m`` entry points may run when imported: the static test covers them.
    names = [n for n in modules(REPO, package) if not n.endswith(".__main__")]
    report = probe(REPO, names, FORBIDDEN[package])
    assert Path(report["files"][package]).parent.resolve() == (REPO / package).resolve()
    assert not report["errors"], "\n".join(f"{n}:\n{tb}" for n, tb in report["errors"].items())
    bad = runtime_violations(report)
    assert not bad, "\n".join(bad)
    assert set(EXPECTED[package]) <= set(report["loaded"])


def test_the_checks_name_the_module_that_breaks_the_layering(tmp_path: Path) -> None:
    """A made-up package whose ``b`` reaches ``http`` through the standard library's
    ``xmlrpc.client`` and whose ``ns.c.f`` (in a folder without ``__init__.py``) imports it
    lazily: both checks find them, and the run time check names ``b`` although ``a`` (which
    imports ``b``) was imported first."""
    pkg = tmp_path / "layered"
    (pkg / "ns").mkdir(parents=True)
    files = {
        "__init__.py": "",
        "a.py": "from . import b\n",
        "b.py": "import xmlrpc.client\n",
        "ns/c.py": "def f():\n    from http import cookies\n",
    }
    for rel, text in files.items():
        (pkg / rel).write_text(text)
    found = modules(tmp_path, "layered")
    assert sorted(found) == ["layered", "layered.a", "layered.b", "layered.ns.c"]
    assert imported_names("layered.a", found["layered.a"]) == [(1, "layered")]
    assert static_violations(tmp_path, "layered", ("http",)) == ["layered/ns/c.py:2: import http"]
    assert static_violations(tmp_path, "layered", ("xmlrpc",)) == [
        "layered/b.py:1: import xmlrpc.client"
    ]
    report = probe(tmp_path, sorted(found), ("http",))
    assert not report["errors"]
    assert report["chains"]["http"][:3] == ["layered.a", "layered.b", "xmlrpc.client"]


#: The one module of planner/ that reads the environment: the command line, an edge (the
#: service reads the same variables in backend/settings.py and passes them in).
ENVIRONMENT_EDGE = "planner.cli"


def environment_reads(tree: ast.AST) -> list[int]:
    """Lines that read the process environment: ``os.environ``, ``os.getenv``, ``os.environb``,
    or those names imported from ``os``."""
    names = {"environ", "environb", "getenv", "getenvb"}
    lines = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute):
            if node.attr in names and isinstance(node.value, ast.Name) and node.value.id == "os":
                lines.append(node.lineno)
        elif isinstance(node, ast.ImportFrom) and node.module == "os":
            lines += [node.lineno for alias in node.names if alias.name in names]
    return lines


def test_the_planner_reads_no_environment_variables_outside_its_edge() -> None:
    found = [
        f"{path.relative_to(REPO)}:{line}"
        for name, path in modules(REPO, "planner").items()
        if name != ENVIRONMENT_EDGE
        for line in environment_reads(ast.parse(path.read_text(), str(path)))
    ]
    assert not found, f"environment read inside planner/ (pass the value in): {found}"


def test_the_environment_check_sees_the_ways_of_reading_it() -> None:
    reads = "import os\nfrom os import getenv\na = os.environ['A']\nb = os.getenv('B')\n"
    assert sorted(environment_reads(ast.parse(reads))) == [2, 3, 4]
