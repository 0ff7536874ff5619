"""Findings 4–6, 8 and 9 over plain HTTP against a live server: security headers, the local
mode's Host and Origin checks, cross-site websockets, and the body limit while streaming."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from pathlib import Path

import pytest
from frontend_helpers import LiveApp, settings_for, zip_bundle
from helpers import box


@pytest.fixture(scope="module")
def local(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveApp]:
    settings = settings_for(tmp_path_factory.mktemp("edge"), executor="none")
    with LiveApp(settings) as live:
        yield live


@pytest.fixture(scope="module")
def design(local: LiveApp) -> int:
    data = zip_bundle({"a": box((1, 1, 1), (0, 0, 0.5)), "b": box((1, 1, 1), (0, 0, 1.5))})
    with local.client() as c:
        r = c.post("/api/designs", files={"file": ("two.zip", data)})
        assert r.status_code == 201, r.text
        return int(r.json()["id"])


@pytest.fixture(scope="module")
def job(local: LiveApp, design: int) -> int:
    with local.client() as c:
        r = c.post("/api/jobs", json={"design_id": design, "params": {"paths": False}})
        assert r.status_code == 201, r.text
        return int(r.json()["id"])


@pytest.mark.parametrize(
    "path",
    [
        "/",
        "/upload",
        "/jobs/1",
        "/assets/app.js",
        "/viser/jobs/1/",
        "/api/designs",
        "/api/openapi.json",
        "/api/designs/999",
        "/nowhere",
    ],
)
def test_every_response_carries_the_security_headers(local: LiveApp, path: str) -> None:
    with local.client() as c:
        h = c.get(path).headers
    csp = h.get("content-security-policy", "")
    assert "default-src 'self'" in csp and "frame-ancestors 'none'" in csp
    scripts = csp.split("script-src")[1].split(";")[0]
    assert "'unsafe-inline'" not in scripts and "http" not in scripts
    assert h["x-content-type-options"] == "nosniff"
    assert h["x-frame-options"] == "DENY"
    assert h["referrer-policy"] == "same-origin"


def test_the_api_docs_admit_only_their_own_inline_script(local: LiveApp) -> None:
    with local.client() as c:
        r = c.get("/api/docs")
    csp = r.headers["content-security-policy"]
    assert r.status_code == 200 and "'sha256-" in csp and "unsafe-inline" not in csp
    assert "frame-ancestors 'none'" in csp


def test_no_page_has_inline_script() -> None:
    static = Path(__file__).resolve().parents[2] / "frontend" / "static"
    for page in static.glob("*.html"):
        text = page.read_text()
        assert text.count("<script") == text.count("<script src=") + text.count(
            '<script type="module" src='
        ), page.name
        assert " on" not in text.replace("noscript", ""), page.name


@pytest.mark.parametrize("host", ["evil.example", "evil.example:8000", "127.0.0.1.nip.io"])
def test_local_mode_refuses_a_foreign_host_name(local: LiveApp, host: str) -> None:
    with local.client() as c:
        r = c.get("/api/designs", headers={"Host": host})
    assert r.status_code == 421, r.text
    assert r.headers["content-type"].startswith("application/problem+json")
    assert "localhost" in r.json()["detail"]
    with local.client() as c:
        assert c.get("/api/designs", headers={"Host": f"localhost:{local.port}"}).is_success


@pytest.mark.parametrize(
    "headers",
    [
        {"Origin": "http://evil.example"},
        {"Origin": "null"},
        {"Sec-Fetch-Site": "cross-site"},
        {"Origin": "http://localhost:1", "Sec-Fetch-Site": "same-site"},
    ],
)
def test_local_mode_refuses_cross_site_actions(
    local: LiveApp, job: int, design: int, headers: dict[str, str]
) -> None:
    data = zip_bundle({"x": box((1, 1, 1), (0, 0, 0.5))})
    with local.client() as c:
        cancel = c.post(f"/api/jobs/{job}/cancel", headers=headers)
        upload = c.post("/api/designs", files={"file": ("x.zip", data)}, headers=headers)
        delete = c.delete(f"/api/designs/{design}", headers=headers)
        assert c.get(f"/api/jobs/{job}").json()["status"] == "queued"
        assert c.get(f"/api/designs/{design}").status_code == 200
    for r in (cancel, upload, delete):
        assert r.status_code == 403, r.text
        assert r.json()["code"] == "cross-site-request"


def test_local_mode_accepts_its_own_pages_and_scripts(local: LiveApp, design: int) -> None:
    with local.client() as c:
        own = {"Origin": local.url, "Sec-Fetch-Site": "same-origin"}
        r = c.post("/api/jobs", json={"design_id": design, "params": {}}, headers=own)
        assert r.status_code == 201, r.text
        # A script sends neither header.
        assert c.post(f"/api/jobs/{r.json()['id']}/cancel").status_code in (200, 202)


def test_a_websocket_from_another_origin_is_refused(local: LiveApp) -> None:
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    url = f"ws://127.0.0.1:{local.port}/viser/designs/1/"
    for origin in ("http://evil.example", f"http://localhost:{local.port + 1}"):
        with pytest.raises(InvalidStatus):
            connect(url, origin=origin, subprotocols=["viser-v1.1.1"])  # type: ignore[arg-type,list-item]


def _chunked_post(port: int, path: str, total: int, headers: str = "") -> tuple[int, int]:
    """POST ``total`` bytes chunked (no Content-Length); (status, bytes sent before it came)."""
    body = b'--b\r\nContent-Disposition: form-data; name="file"; filename="x.zip"\r\n\r\n'
    with socket.create_connection(("127.0.0.1", port), timeout=60) as s:
        s.sendall(
            (
                f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n{headers}"
                "Content-Type: multipart/form-data; boundary=b\r\n"
                "Transfer-Encoding: chunked\r\n\r\n"
            ).encode()
        )
        sent = 0
        chunk = body + b"\0" * (1 << 20)
        s.settimeout(0.001)
        reply = b""
        while sent < total:
            try:
                s.sendall(b"%x\r\n%s\r\n" % (len(chunk), chunk))
            except OSError:
                break
            sent += len(chunk)
            chunk = b"\0" * (1 << 20)
            try:
                reply += s.recv(65536)
                if reply:
                    break
            except (TimeoutError, BlockingIOError):
                pass
        s.settimeout(30)
        while b"\r\n" not in reply:
            more = s.recv(65536)
            if not more:
                break
            reply += more
    return int(reply.split(b" ", 2)[1]), sent


def test_a_chunked_upload_without_length_stops_at_the_limit(
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    limit = 2 << 20
    folder = tmp_path_factory.mktemp("chunked")
    for auth in ("local", "token"):
        settings = settings_for(folder / auth, executor="none", auth=auth, max_upload_bytes=limit)
        with LiveApp(settings) as live:
            status, sent = _chunked_post(live.port, "/api/designs", 64 << 20)
        assert status == 413, (auth, status)
        # Refused while it streamed, not after all 64 MiB.
        assert sent < 16 << 20, (auth, sent)


def test_an_announced_oversize_body_is_refused_unread(local: LiveApp) -> None:
    limit = local.app.state.montage.settings.max_upload_bytes
    with socket.create_connection(("127.0.0.1", local.port), timeout=30) as s:
        s.sendall(
            (
                f"POST /api/designs HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                f"Content-Length: {limit * 2}\r\nContent-Type: application/zip\r\n\r\nx"
            ).encode()
        )
        reply = s.recv(65536)
    assert reply.startswith(b"HTTP/1.1 413"), reply[:200]
    assert f'"limit":{limit}'.encode() in reply
