"""Fixtures of the backend tests: each test its own SQLite file; servers on loopback."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

HERE = Path(__file__).resolve().parent
# backend_helpers and the failure-injection engine are imported by name, here and in children.
sys.path.insert(0, str(HERE))

from backend_helpers import REPO, Clock, LiveServer  # noqa: E402

from backend.store import Store, models  # noqa: E402


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers",
        "services: needs Redis and PostgreSQL from tests/backend/services.sh "
        "(MONTAGE_TEST_REDIS_URL, MONTAGE_TEST_POSTGRES_URL)",
    )


@pytest.fixture(scope="session", autouse=True)
def _children_import_this_checkout() -> Iterator[None]:
    """Planning children of in-process servers inherit this PYTHONPATH: this checkout's
    packages (whatever the venv's editable install points at) and :mod:`failing_engine`."""
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(HERE), str(REPO), old) if p)
    yield
    if old is None:
        os.environ.pop("PYTHONPATH", None)
    else:
        os.environ["PYTHONPATH"] = old


@pytest.fixture
def client(server: LiveServer, request: pytest.FixtureRequest) -> Iterator[httpx.Client]:
    """A client of a fresh account (the test's own data on the module's ``server``, which
    runs with ``auth="token"``)."""
    token = server.state.accounts.create_token(f"user-{request.node.name}")
    with server.client(token) as c:
        yield c


@pytest.fixture
def db_url(tmp_path: Path) -> str:
    """A SQLite file of this test's own."""
    return f"sqlite:///{tmp_path / 'montage.sqlite'}"


@pytest.fixture
def store(db_url: str) -> Iterator[Store]:
    """A migrated store on the test's own SQLite file."""
    s = Store(db_url)
    s.migrate()
    yield s
    s.dispose()


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> Clock:
    """The job table's clock, moved forward by the test (:class:`backend_helpers.Clock`)."""
    c = Clock(models.utcnow)
    monkeypatch.setattr(models, "utcnow", c.now)
    return c
