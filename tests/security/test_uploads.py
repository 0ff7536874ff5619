"""Findings 10–12 against a live server: the element limit and JSON depth are checked before
any mesh is parsed, and bad characters in names and ids get a 422 naming the field; on the
real wall_52 (``elements.json``) and on dirty copies of it."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from frontend_helpers import LiveApp, settings_for
from helpers import SHARED_DESIGNS, box, bundle, obj_bytes, zip_bytes

WALL = SHARED_DESIGNS / "wall_52"


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveApp]:
    with LiveApp(settings_for(tmp_path_factory.mktemp("uploads"), executor="none")) as live:
        yield live


def _post(app: LiveApp, data: bytes, filename: str = "d.zip", **form: str) -> tuple[int, dict]:
    with app.client() as c:
        r = c.post("/api/designs", files={"file": (filename, data)}, data=form)
    assert r.headers["content-type"].startswith("application/problem+json") or r.is_success
    return r.status_code, r.json()


def _wall(change: dict[int, str] | None = None) -> bytes:
    """wall_52 as a ZIP, with some element ids replaced in ``elements.json`` (the checks
    refuse them before any mesh is looked for)."""
    doc = json.loads((WALL / "elements.json").read_text())
    files = {f"meshes/{m.name}": m.read_bytes() for m in (WALL / "meshes").glob("*.obj")}
    for i, element in enumerate(doc["elements"]):
        if change and i in change:
            element["id"] = change[i]
    files["elements.json"] = json.dumps(doc).encode()
    return zip_bytes(files)


def test_the_real_wall_still_uploads(app: LiveApp) -> None:
    status, doc = _post(app, _wall())
    assert status == 201, doc
    assert doc["elements"] == 52


def test_100000_elements_are_refused_before_any_mesh_is_read(app: LiveApp) -> None:
    cube = obj_bytes(box((0.2, 0.2, 0.2)))
    elements = [{"id": f"e{i}", "mesh": "meshes/a.obj"} for i in range(100_000)]
    data = bundle({}, elements, raw={"meshes/a.obj": cube})
    start = time.monotonic()
    status, doc = _post(app, data)
    seconds = time.monotonic() - start
    assert status == 413, doc
    assert doc["field"] == "elements" and doc["limit"] == 5000
    assert seconds < 5, seconds


def test_a_design_json_nested_100000_deep_is_a_422(app: LiveApp) -> None:
    deep = b'{"format": "montage.design/1", "x": ' + b"[" * 100_000 + b"]" * 100_000 + b"}"
    status, doc = _post(app, zip_bytes({"design.json": deep}))
    assert status == 422, doc
    assert doc["code"] == "json-too-deep" and doc["field"] == "design.json"
    with app.client() as c:
        assert c.get("/api/designs").is_success  # the server is still there


@pytest.mark.parametrize(
    ("bad", "what"),
    [("a\x00b", "nul"), ("a\ud800b", "surrogate"), ("a\x1bb", "control"), ("a\nb", "control")],
)
def test_a_bad_character_in_an_element_id_names_the_field(
    app: LiveApp, bad: str, what: str
) -> None:
    status, doc = _post(app, _wall({7: bad}))
    assert status == 422, doc
    assert doc["field"] == "elements[7].id", doc
    assert what in doc["detail"].lower() or (what == "control" and "control" in doc["detail"])


@pytest.mark.parametrize("bad", ["wall\x00", "wall\udc80", "wall\x07"])
def test_a_bad_character_in_the_design_name_names_the_field(app: LiveApp, bad: str) -> None:
    data = bundle({"a": box((1, 1, 1), (0, 0, 0.5))}, name=bad)
    status, doc = _post(app, data)
    assert status == 422 and doc["field"] == "name", doc
    # The name given with the upload is checked too.
    ok = bundle({"a": box((1, 1, 1), (0, 0, 0.5))})
    status, doc = _post(app, ok, "ok.zip", name="x\x00y")
    assert status == 422 and doc["field"] == "name", doc


def test_tests_run_on_the_shared_wall() -> None:
    assert (WALL / "elements.json").is_file(), f"needs {WALL}"
    assert Path(WALL).name == "wall_52"
