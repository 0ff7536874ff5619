"""The security findings of issue 25, each against a real server on loopback.

Servers are real uvicorns (``LiveApp``, with websockets) in threads of the test process; the
XSS findings run in Debian's headless Chromium (tests/e2e/browser.py), with a hostile
websocket server of their own on another loopback port.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "frontend"))
sys.path.insert(0, str(HERE.parent / "e2e"))
