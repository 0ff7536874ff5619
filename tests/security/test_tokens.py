"""Finding 7 against a live server in token mode: the pages hold the token in an HttpOnly,
SameSite=Strict cookie set by a login exchange, tokens expire and can be revoked (API route and
``montage token revoke``), and scripts keep bearer tokens."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path

import httpx
import pytest
from frontend_helpers import LiveApp, settings_for

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveApp]:
    settings = settings_for(tmp_path_factory.mktemp("tokens"), executor="none", auth="token")
    with LiveApp(settings) as live:
        yield live


def _accounts(app: LiveApp):  # type: ignore[no-untyped-def]
    return app.app.state.montage.accounts


def test_the_login_exchange_sets_an_httponly_strict_cookie(app: LiveApp) -> None:
    token = _accounts(app).create_token("alice", "browser")
    with httpx.Client(base_url=app.url) as c:
        assert c.get("/api/designs").status_code == 401
        r = c.post("/api/session", headers={"Authorization": f"Bearer {token}"})
        assert r.status_code == 204, r.text
        cookie = r.headers["set-cookie"]
        assert cookie.startswith("montage_session=")
        low = cookie.lower()
        assert "httponly" in low and "samesite=strict" in low and "path=/" in low
        # The cookie alone authenticates the pages' requests.
        assert c.get("/api/designs").status_code == 200
        assert c.delete("/api/session").status_code == 204
        assert c.get("/api/designs").status_code == 401
    # A wrong token sets nothing.
    with httpx.Client(base_url=app.url) as c:
        r = c.post("/api/session", headers={"Authorization": "Bearer mtg_wrong"})
        assert r.status_code == 401 and "set-cookie" not in r.headers


def test_the_pages_keep_no_token_in_local_storage() -> None:
    script = (REPO / "frontend" / "static" / "app.js").read_text()
    assert "localStorage.setItem" not in script and "localStorage.getItem" not in script
    assert "document.cookie = `" not in script


def test_scripts_keep_bearer_tokens(app: LiveApp) -> None:
    token = _accounts(app).create_token("bob", "script")
    with app.client(token) as c:
        assert c.get("/api/designs").status_code == 200


def test_a_token_expires(app: LiveApp) -> None:
    accounts = _accounts(app)
    gone = accounts.create_token("carol", "short", expires_in=timedelta(seconds=-1))
    with app.client(gone) as c:
        r = c.get("/api/designs")
    assert r.status_code == 401 and r.json()["code"] == "token-expired"
    fresh = accounts.create_token("carol", "day", expires_in=timedelta(days=1))
    with httpx.Client(base_url=app.url) as c:
        r = c.post("/api/session", headers={"Authorization": f"Bearer {fresh}"})
        max_age = int(r.headers["set-cookie"].lower().split("max-age=")[1].split(";")[0])
        assert 86000 < max_age <= 86400


def test_a_token_is_revoked_over_the_api(app: LiveApp) -> None:
    token = _accounts(app).create_token("dave", "laptop")
    with app.client(token) as c:
        assert c.get("/api/designs").status_code == 200
        assert c.post("/api/tokens/revoke").status_code == 204
        r = c.get("/api/designs")
    assert r.status_code == 401 and r.json()["code"] == "token-revoked"


@pytest.mark.slow
def test_montage_token_revoke(app: LiveApp, tmp_path: Path) -> None:
    url = app.app.state.montage.settings.url
    env = {**os.environ, "PYTHONPATH": str(REPO), "MONTAGE_DATABASE_URL": url}
    cli = [sys.executable, "-m", "backend.cli", "token"]
    minted = subprocess.run(
        [*cli, "erin", "--expires-days", "30"], env=env, capture_output=True, text=True, check=True
    )
    token = minted.stdout.strip()
    with app.client(token) as c:
        assert c.get("/api/designs").status_code == 200
    done = subprocess.run([*cli, "revoke", token], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    with app.client(token) as c:
        assert c.get("/api/designs").json()["code"] == "token-revoked"
    again = subprocess.run([*cli, "revoke", token], env=env, capture_output=True, text=True)
    assert again.returncode == 1 and "revoked already" in again.stderr
