"""End-to-end tests: Playwright driving Debian's Chromium against the real app.

The app runs on a real uvicorn on a free loopback port, with the real engine in embedded
workers; the browser is ``/usr/bin/chromium`` (``apt-get install chromium``), never one that
Playwright downloads. Software WebGL draws viser's scene, so the tests wait for what the page
says rather than for pixels. Screenshots go to a temporary folder (``MONTAGE_E2E_SHOTS`` keeps
them elsewhere).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

HERE = Path(__file__).resolve().parent
# The live-app helpers are shared with the review's tests.
sys.path.insert(0, str(HERE.parent / "frontend"))
sys.path.insert(0, str(HERE))

from frontend_helpers import LiveApp, settings_for  # noqa: E402


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "e2e: drives a real Chromium against a live server (tests/e2e)"
    )


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveApp]:
    """The whole app with the real engine, two embedded workers."""
    tmp = tmp_path_factory.mktemp("e2e")
    with LiveApp(settings_for(tmp, workers=2, lease_seconds=60, heartbeat_seconds=2)) as live:
        yield live


@pytest.fixture(scope="session")
def shots(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Where the screenshots go."""
    folder = os.environ.get("MONTAGE_E2E_SHOTS")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        return Path(folder)
    return tmp_path_factory.mktemp("shots")


@pytest.fixture
def page(browser: Any) -> Iterator[Any]:
    """A fresh browser tab (its own context: cookies, storage) of 1280 × 860."""
    context = browser.new_context(viewport={"width": 1280, "height": 860})
    tab = context.new_page()
    tab.set_default_timeout(60_000)
    yield tab
    context.close()
