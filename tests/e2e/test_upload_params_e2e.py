"""The upload page's design parameters in a real browser: what the loader assumed is listed,
and a changed parameter re-checks the stored file without a new drop (the real wall_52 GLB)."""

from __future__ import annotations

import base64
from typing import Any

import pytest
from frontend_helpers import LiveApp
from helpers import SHARED_DESIGNS

pytestmark = pytest.mark.e2e

WALL_GLB = SHARED_DESIGNS / "wall_52" / "design.glb"


def _drop(page: Any, name: str, data: bytes) -> None:
    page.evaluate(
        """([b64, name]) => {
            const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
            const dt = new DataTransfer();
            dt.items.add(new File([bytes], name));
            const zone = document.getElementById("dropzone");
            for (const type of ["dragover", "drop"]) {
              zone.dispatchEvent(new DragEvent(type, { dataTransfer: dt, bubbles: true }));
            }
        }""",
        [base64.b64encode(data).decode(), name],
    )


def _mass(page: Any) -> str:
    return str(page.locator("#design .stat", has_text="Mass").locator(".value").inner_text())


@pytest.mark.slow  # a live app and a real browser: about 8 s
def test_assumed_parameters_and_a_recheck_without_a_new_drop(server: LiveApp, page: Any) -> None:
    page.goto(server.url + "/upload")
    _drop(page, "wall.glb", WALL_GLB.read_bytes())
    page.locator("#design").wait_for()
    design = page.locator("#design").get_attribute("data-design")
    assumed = page.locator("#assumed li")
    names = {assumed.nth(i).get_attribute("data-parameter") for i in range(assumed.count())}
    assert {"material", "friction", "up_axis"} <= names
    assert page.locator("input[name=friction]").get_attribute("placeholder") == "0.6 (assumed)"
    timber = _mass(page)

    page.fill("input[name=material]", "stone")
    page.locator("input[name=material]").dispatch_event("change")
    page.wait_for_function("!document.querySelector('#assumed li[data-parameter=material]')")
    assert page.locator("#design").get_attribute("data-design") == design  # the same design
    assert _mass(page) != timber and "6,284" in _mass(page).replace(".", ",")

    page.fill("input[name=material]", "unobtainium")
    page.locator("input[name=material]").dispatch_event("change")
    page.locator("#problem").wait_for()
    assert "density" in page.locator("#problem").inner_text()
    with server.client() as c:
        assert c.get(f"/api/designs/{design}").json()["options"]["material"] == "stone"
