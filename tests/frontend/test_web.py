"""The frontend's routes: pages, assets, the preview, the review's page and redirects."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient
from frontend_helpers import settings_for, zip_bundle
from helpers import box

from backend.api import create_app
from frontend.preview import hull_2d, preview_svg
from frontend.web import TOKEN_COOKIE, _base_url, _token
from planner import Design


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    app = create_app(settings_for(tmp_path_factory.mktemp("web"), executor="none"))
    with TestClient(app, base_url="http://127.0.0.1") as c:
        yield c


@pytest.mark.parametrize(
    ("path", "marker"),
    [
        ("/", "/assets/home.js"),
        ("/upload", "/assets/upload.js"),
        ("/jobs/3", "/assets/job.js"),
        ("/plans/3", "/assets/plan.js"),
    ],
)
def test_pages_are_plain_html_with_their_script(client: TestClient, path: str, marker: str) -> None:
    r = client.get(path)
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/html")
    assert marker in r.text


def test_assets_and_nothing_else(client: TestClient) -> None:
    r = client.get("/assets/app.js")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/javascript")
    assert client.get("/assets/app.css").headers["content-type"].startswith("text/css")
    assert client.get("/assets/..%2Fweb.py").status_code == 404
    assert client.get("/assets/nope.js").status_code == 404
    assert client.get("/assets/web.py").status_code == 404


def test_the_api_still_answers_first(client: TestClient) -> None:
    assert client.get("/api/health").status_code == 200
    r = client.get("/api/nothing")
    assert r.status_code == 404 and r.headers["content-type"] == "application/problem+json"
    # A wrong method on an API route is the API's 405, not a page.
    assert client.delete("/api/designs").status_code == 405


def test_review_links_redirect_to_the_review_path(client: TestClient) -> None:
    r = client.get("/viser/?job=5&compare=7", follow_redirects=False)
    assert r.status_code == 307 and r.headers["location"] == "/viser/jobs/5,7/"
    assert client.get("/viser/?job=5", follow_redirects=False).headers["location"] == (
        "/viser/jobs/5/"
    )
    assert client.get("/viser/?design=2", follow_redirects=False).headers["location"] == (
        "/viser/designs/2/"
    )
    assert client.get("/viser/", follow_redirects=False).headers["location"] == "/"


def test_the_review_page_wraps_vizers_client(client: TestClient) -> None:
    r = client.get("/viser/jobs/5,7/")
    assert r.status_code == 200 and '<script src="/viser-client/loader.js">' in r.text
    assert "__viserZstdWasm" in client.get("/viser-client/loader.js").text
    assert client.get("/viser/jobs/5/").status_code == 200
    assert client.get("/viser/jobs/x/").status_code == 404
    assert client.get("/viser/jobs/1,2,3/").status_code == 404


def test_preview_of_an_uploaded_design(client: TestClient) -> None:
    data = zip_bundle({"a": box((1, 1, 1), (0, 0, 0.5)), "b": box((1, 1, 1), (1, 0, 0.5))})
    design = client.post("/api/designs", files={"file": ("two.zip", data)}).json()
    r = client.get(f"/designs/{design['id']}/preview.svg")
    assert r.status_code == 200 and r.headers["content-type"] == "image/svg+xml"
    assert r.text.count("data-element=") == 2
    assert client.get("/designs/999/preview.svg").status_code == 404


def test_preview_draws_every_element_outline(wall_design: Design) -> None:
    svg = preview_svg(wall_design)
    assert svg.startswith("<svg") and svg.count("data-element=") == 3
    assert 'aria-label="test: 3 elements"' in svg


def test_hull_of_a_square_with_inner_points() -> None:
    import numpy as np

    pts = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.2, 0.7]], dtype=float)
    hull = hull_2d(pts)
    assert len(hull) == 4
    assert {tuple(p) for p in hull} == {(0, 0), (1, 0), (1, 1), (0, 1)}


def test_credentials_come_from_the_header_or_the_pages_cookie() -> None:
    assert _token({"authorization": "Bearer abc"}, {TOKEN_COOKIE: "zzz"}) == "abc"
    assert _token({}, {TOKEN_COOKIE: "zzz"}) == "zzz"
    assert _token({}, {}) is None
    assert _base_url({"server": ("0.0.0.0", 8000)}) == "http://127.0.0.1:8000"
    assert _base_url({"server": ("::1", 81)}) == "http://[::1]:81"
