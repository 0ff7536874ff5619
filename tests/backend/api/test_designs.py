"""``/api/designs`` on a real uvicorn: uploads of every real design and sample, bad uploads as
problems naming the element, limits, ownership, pagination, download, delete."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from backend_helpers import (
    LiveServer,
    bundle,
    make_settings,
    sample_files,
    shared_designs,
    upload,
    wall_zip,
    zip_bytes,
)
from helpers import SHARED_DESIGNS, box, obj_bytes

MiB = 1024 * 1024


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    tmp = tmp_path_factory.mktemp("designs")
    settings = make_settings(
        tmp, auth="token", executor="none", max_unpacked_bytes=4 * MiB, max_files=1000
    )
    with LiveServer(settings) as srv:
        yield srv


@pytest.fixture(scope="module")
def tight(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    tmp = tmp_path_factory.mktemp("tight")
    settings = make_settings(
        tmp, auth="token", executor="none", max_upload_bytes=200_000, max_elements=5
    )
    with LiveServer(settings) as srv:
        yield srv


def _problem(r: httpx.Response, status: int, code: str) -> dict[str, object]:
    assert r.status_code == status, r.text
    assert r.headers["content-type"].startswith("application/problem+json")
    body: dict[str, object] = r.json()
    assert body["code"] == code and body["status"] == status, body
    assert body["type"] == f"https://montage.invalid/problems/{code}"
    assert isinstance(body["detail"], str) and body["detail"]
    return body


REAL = shared_designs()


@pytest.mark.skipif(not REAL, reason=f"no real designs in {SHARED_DESIGNS}")
@pytest.mark.parametrize(("key", "filename", "data", "form"), REAL, ids=[r[0] for r in REAL])
def test_upload_each_real_design(
    client: httpx.Client, key: str, filename: str, data: bytes, form: dict[str, str]
) -> None:
    expected = int(key.split("/")[0].rsplit("_", 1)[1])
    r = upload(client, data, filename, **form)
    assert r.status_code == 201, r.text
    design = r.json()
    assert r.headers["location"] == f"/api/designs/{design['id']}"
    assert design["elements"] == expected and design["summary"]["elements"] == expected
    assert (
        design["valid"]
        and design["summary"]["components"] >= 1
        and design["summary"]["contacts"] > 0
    )
    assert design["options"]["supports"] == [s for s in form.get("supports", "").split(",") if s]
    assert client.get(f"/api/designs/{design['id']}").json() == design
    got = client.get(f"/api/designs/{design['id']}/file")
    assert got.status_code == 200 and got.content == data


SAMPLES = sample_files()


@pytest.mark.parametrize("path", SAMPLES or [None], ids=[p.name for p in SAMPLES] or ["none"])
def test_upload_each_sample(client: httpx.Client, path: Path | None) -> None:
    if path is None:
        pytest.skip("no sample bundles in samples/ yet")
    r = upload(client, path.read_bytes(), path.name)
    assert r.status_code == 201, r.text
    assert r.json()["summary"]["components"] == 1


def test_the_timber_frame_needs_its_supports(client: httpx.Client) -> None:
    folder = SHARED_DESIGNS / "timber_reciprocal_144"
    if not folder.is_dir():
        pytest.skip("no timber design")
    r = upload(client, (folder / "design.glb").read_bytes(), "design.glb", overlaps="joints")
    body = _problem(r, 422, "no-support")
    assert "b068" in str(body["detail"])


def _bad_cases() -> list[tuple[str, str, bytes, dict[str, str], int, str, str | None, str | None]]:
    """(id, filename, bytes, form, status, code, element, field) for each kind of bad upload."""
    cube = box((1, 1, 1), (0, 0, 0.5))
    top = box((1, 1, 1), (0.2, 0, 1.5))
    ok = {"base": cube, "top": top}
    dj = json.dumps({"elements": [{"id": "a", "mesh": "meshes/a.obj", "support": True}]}).encode()
    flat = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\nf 3 2 1\nf 4 3 1\n"
    nan = obj_bytes(box((1, 1, 1))).replace(b"v -0.5", b"v nan", 1)
    glb = (
        (SHARED_DESIGNS / "wall_52" / "design.glb").read_bytes()
        if SHARED_DESIGNS.is_dir()
        else b"glTF"
    )
    row = {f"w{i}": box((1, 1, 1), (1.0 * i, 0, 0.5)) for i in range(6)}
    pose0 = {"position": [0, 0, 1.5], "quaternion_wxyz": [0, 0, 0, 0]}
    return [
        (
            "unknown-format",
            "notes.txt",
            b"not a design",
            {},
            415,
            "format-unsupported",
            None,
            "notes.txt",
        ),
        (
            "zip-parent-path",
            "x.zip",
            zip_bytes({"design.json": dj, "../evil.obj": b"v 0 0 0"}),
            {},
            422,
            "zip-unsafe-path",
            None,
            "../evil.obj",
        ),
        (
            "zip-link",
            "x.zip",
            zip_bytes({"design.json": dj}, links={"meshes/a.obj": "/etc/passwd"}),
            {},
            422,
            "zip-link",
            None,
            "meshes/a.obj",
        ),
        (
            "zip-bomb",
            "x.zip",
            zip_bytes({"design.json": dj, "meshes/a.obj": b"\0" * (8 * MiB)}),
            {},
            413,
            "zip-too-large",
            None,
            "meshes/a.obj",
        ),
        (
            "zip-many-files",
            "x.zip",
            zip_bytes({f"f{i}.txt": b"" for i in range(1001)}),
            {},
            413,
            "zip-too-many-files",
            None,
            None,
        ),
        (
            "zip-damaged",
            "x.zip",
            zip_bytes({"design.json": dj})[:40],
            {},
            422,
            "zip-damaged",
            None,
            None,
        ),
        (
            "no-design-json",
            "x.zip",
            zip_bytes({"readme.txt": b"hi"}),
            {},
            422,
            "bundle-no-design",
            None,
            "design.json",
        ),
        (
            "json-invalid",
            "x.zip",
            zip_bytes({"design.json": b"{ not json"}),
            {},
            422,
            "json-invalid",
            None,
            "design.json",
        ),
        (
            "mesh-unparsable",
            "x.zip",
            bundle(
                {},
                elements=[{"id": "slab", "mesh": "meshes/slab.ply", "support": True}],
                raw={"meshes/slab.ply": b"garbage"},
            ),
            {},
            422,
            "mesh-unparsable",
            "slab",
            "elements[0].mesh",
        ),
        (
            "mesh-empty",
            "x.zip",
            bundle(
                {}, elements=[{"id": "e7", "mesh": "meshes/e7.obj"}], raw={"meshes/e7.obj": b""}
            ),
            {},
            422,
            "mesh-empty",
            "e7",
            None,
        ),
        (
            "mesh-degenerate",
            "x.zip",
            bundle(
                {},
                elements=[{"id": "sheet", "mesh": "meshes/sheet.obj"}],
                raw={"meshes/sheet.obj": flat},
            ),
            {},
            422,
            "mesh-degenerate",
            "sheet",
            None,
        ),
        (
            "mesh-not-finite",
            "x.zip",
            bundle(
                {}, elements=[{"id": "b1", "mesh": "meshes/b1.obj"}], raw={"meshes/b1.obj": nan}
            ),
            {},
            422,
            "mesh-not-finite",
            "b1",
            None,
        ),
        (
            "quaternion-zero",
            "x.zip",
            bundle(
                ok,
                elements=[
                    {"id": "base", "mesh": "meshes/base.obj"},
                    {"id": "top", "mesh": "meshes/top.obj", "pose": pose0},
                ],
            ),
            {},
            422,
            "schema-invalid",
            "top",
            "elements[1].pose.quaternion_wxyz",
        ),
        (
            "duplicate-id",
            "x.zip",
            bundle(
                ok,
                elements=[
                    {"id": "base", "mesh": "meshes/base.obj"},
                    {"id": "base", "mesh": "meshes/top.obj"},
                ],
            ),
            {},
            422,
            "duplicate-id",
            "base",
            "elements[1].id",
        ),
        (
            "mesh-missing",
            "x.zip",
            bundle(
                ok,
                elements=[
                    {"id": "base", "mesh": "meshes/base.obj"},
                    {"id": "top", "mesh": "meshes/missing.obj"},
                ],
            ),
            {},
            422,
            "mesh-missing",
            "top",
            "elements[1].mesh",
        ),
        (
            "interpenetrate",
            "x.zip",
            bundle(
                {"b": cube, "c": box((1, 1, 1), (2, 0, 0.5)), "a": box((1, 1, 1), (0.3, 0, 1.4))}
            ),
            {},
            422,
            "elements-interpenetrate",
            None,
            None,
        ),
        (
            "no-support",
            "x.zip",
            bundle(ok, site={"ground_z": -1.0}),
            {},
            422,
            "no-support",
            None,
            "elements",
        ),
        (
            "outside-site",
            "x.zip",
            bundle({**row, "typo": box((1, 1, 1), (4000.0, 0, 0.5))}),
            {},
            422,
            "element-outside-site",
            "typo",
            None,
        ),
        (
            "unknown-support",
            "x.zip",
            bundle(ok),
            {"supports": "nope"},
            422,
            "support-unknown-element",
            "nope",
            None,
        ),
        ("glb-truncated", "design.glb", glb[: len(glb) // 3], {}, 422, "gltf-damaged", None, None),
        (
            "3dm-damaged",
            "x.3dm",
            b"3D Geometry File Format  garbage" + b"\0" * 64,
            {},
            422,
            "3dm-damaged",
            None,
            "design.3dm",
        ),
    ]


BAD = _bad_cases()


@pytest.mark.parametrize(
    ("key", "filename", "data", "form", "status", "code", "element", "field"),
    BAD,
    ids=[b[0] for b in BAD],
)
def test_bad_uploads_are_problems_naming_the_element(
    client: httpx.Client,
    key: str,
    filename: str,
    data: bytes,
    form: dict[str, str],
    status: int,
    code: str,
    element: str | None,
    field: str | None,
) -> None:
    body = _problem(upload(client, data, filename, **form), status, code)
    if element is not None:
        assert body["element"] == element
    if field is not None:
        assert body["field"] == field
    if key == "interpenetrate":
        assert {body["element"], *body["others"]} == {"a", "b"}  # type: ignore[misc]
    assert client.get("/api/designs").json()["count"] == 0  # nothing was stored


def test_limits_of_size_and_elements(tight: LiveServer) -> None:
    token = tight.state.accounts.create_token("limits")
    with tight.client(token) as c:
        body = _problem(upload(c, b"\0" * 300_000, "big.zip"), 413, "upload-too-large")
        assert body["limit"] == 200_000
        body = _problem(upload(c, wall_zip(3, 2), "w.zip"), 413, "too-many-elements")
        assert "5" in str(body["detail"])
        assert upload(c, wall_zip(2, 2), "w.zip").status_code == 201


def test_form_fields_are_checked(client: httpx.Client) -> None:
    body = _problem(
        upload(client, wall_zip(2, 1), "w.zip", supports="a b"), 422, "supports-invalid"
    )
    assert body["field"] == "supports"
    body = _problem(
        upload(client, wall_zip(2, 1), "w.zip", overlaps="sometimes"), 422, "request-invalid"
    )
    assert body["errors"]
    _problem(client.post("/api/designs", data={"name": "no file"}), 422, "request-invalid")


def test_list_pages_newest_first(client: httpx.Client) -> None:
    ids = [
        upload(client, wall_zip(2, 1), f"w{i}.zip", name=f"wall {i}").json()["id"] for i in range(3)
    ]
    page = client.get("/api/designs", params={"limit": 2}).json()
    assert page["count"] == 3 and [d["id"] for d in page["data"]] == ids[::-1][:2]
    assert page["data"][0]["name"] == "wall 2"
    rest = client.get("/api/designs", params={"limit": 2, "offset": 2}).json()
    assert [d["id"] for d in rest["data"]] == ids[:1]
    _problem(client.get("/api/designs", params={"limit": 0}), 422, "request-invalid")


def test_nobody_reads_or_deletes_another_accounts_design(
    server: LiveServer, client: httpx.Client
) -> None:
    design = upload(client, wall_zip(2, 1)).json()
    other = server.state.accounts.create_token("mallory")
    with server.client(other) as c:
        for method, path in (("GET", ""), ("GET", "/file"), ("DELETE", "")):
            _problem(
                c.request(method, f"/api/designs/{design['id']}{path}"), 404, "design-not-found"
            )
        assert c.get("/api/designs").json()["count"] == 0
        _problem(c.post("/api/jobs", json={"design_id": design["id"]}), 404, "design-not-found")
    with server.client() as anonymous:
        r = anonymous.get("/api/designs")
        _problem(r, 401, "token-missing")
        assert r.headers["www-authenticate"] == "Bearer"
    with server.client("mtg_forged") as forged:
        _problem(forged.get(f"/api/designs/{design['id']}"), 401, "token-unknown")
    assert client.get(f"/api/designs/{design['id']}").status_code == 200


def test_delete_a_design_unless_a_job_is_active(client: httpx.Client) -> None:
    design = upload(client, wall_zip(2, 1)).json()
    job = client.post("/api/jobs", json={"design_id": design["id"]}).json()
    _problem(client.delete(f"/api/designs/{design['id']}"), 409, "design-in-use")
    assert client.post(f"/api/jobs/{job['id']}/cancel").json()["status"] == "cancelled"
    assert client.delete(f"/api/designs/{design['id']}").status_code == 204
    _problem(client.get(f"/api/designs/{design['id']}"), 404, "design-not-found")
    _problem(client.get(f"/api/jobs/{job['id']}"), 404, "job-not-found")


def test_ids_out_of_range_are_422_not_500(client: httpx.Client) -> None:
    for path in ("/api/designs/0", f"/api/designs/{2**53}", "/api/jobs/-1", "/api/designs/abc"):
        _problem(client.get(path), 422, "request-invalid")


def test_openapi_schemas_and_the_free_root(server: LiveServer) -> None:
    with server.client() as c:
        spec = c.get("/api/openapi.json").json()
        assert {
            "/api/designs",
            "/api/jobs",
            "/api/jobs/{job_id}/events",
            "/api/jobs/{job_id}/plan",
        } <= set(spec["paths"])
        assert all(p.startswith("/api/") for p in spec["paths"])
        assert c.get("/api/schemas/design").json()["type"] == "object"
        assert c.get("/api/schemas/plan").json()["title"] == "montage.plan/1"
        assert c.get("/api/health").json()["auth"] == "token"
        # "/" and "/viser" are the frontend's: the API occupies nothing outside /api.
        root = c.get("/")
        assert root.status_code == 200 and "text/html" in root.headers["content-type"]
        _problem(c.get("/api/nothing-here"), 404, "not-found")
        r = c.put("/api/designs")
        assert r.status_code == 405 and r.headers["allow"] == "GET, POST"
        assert c.delete("/api/jobs/1/plan").headers["allow"] == "GET"
