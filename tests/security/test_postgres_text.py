"""Finding 12 on PostgreSQL: a NUL byte or a lone surrogate in a design name or element id is a 422
at the upload (PostgreSQL refuses NUL in text, so it gave a 500, and a job failed 5 times)."""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterator

import pytest
from frontend_helpers import LiveApp, settings_for
from helpers import box, bundle

POSTGRES = os.environ.get("MONTAGE_TEST_POSTGRES_URL")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not POSTGRES,
        reason='needs MONTAGE_TEST_POSTGRES_URL: eval "$(bash tests/backend/services.sh start)"',
    ),
]


@pytest.fixture
def pg_app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveApp]:
    import psycopg

    assert POSTGRES is not None
    name = f"montage_{secrets.token_hex(4)}"
    admin = POSTGRES.replace("postgresql+psycopg://", "postgresql://")
    with psycopg.connect(admin, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    url = POSTGRES.rsplit("/", 1)[0] + "/" + name
    settings = settings_for(tmp_path_factory.mktemp("pg"), database_url=url, executor="embedded")
    try:
        with LiveApp(settings) as live:
            yield live
    finally:
        with psycopg.connect(admin, autocommit=True) as conn:
            conn.execute(f'DROP DATABASE "{name}" WITH (FORCE)')


@pytest.mark.parametrize(
    ("name", "eid", "field"),
    [
        ("wall\x00", "a", "name"),
        ("wall", "a\x00", "elements[0].id"),
        ("wall", "a\ud800", "elements[0].id"),
    ],
)
def test_bad_text_is_a_422_on_postgresql(pg_app: LiveApp, name: str, eid: str, field: str) -> None:
    data = bundle(
        {"m": box((1, 1, 1), (0, 0, 0.5))}, [{"id": eid, "mesh": "meshes/m.obj"}], name=name
    )
    with pg_app.client() as c:
        r = c.post("/api/designs", files={"file": ("d.zip", data)})
        assert r.status_code == 422, r.text
        assert r.json()["field"] == field
        assert c.get("/api/designs").json()["count"] == 0
        assert c.get("/api/jobs").json()["count"] == 0
