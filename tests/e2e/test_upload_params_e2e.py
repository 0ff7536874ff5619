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
    # the page's CSP forbids eval, which wait_for_function's string would need
    page.locator("#assumed li[data-parameter=material]").wait_for(state="detached")
    assert page.locator("#design").get_attribute("data-design") == design  # the same design
    assert _mass(page) != timber and "6,284" in _mass(page).replace(".", ",")

    page.fill("input[name=material]", "unobtainium")
    page.locator("input[name=material]").dispatch_event("change")
    page.locator("#problem").wait_for()
    assert "density" in page.locator("#problem").inner_text()
    with server.client() as c:
        assert c.get(f"/api/designs/{design}").json()["options"]["material"] == "stone"


def _compas_stack() -> bytes:
    """Four blocks stacked on a support, as compas_assembly writes them."""
    compas = pytest.importorskip("compas")
    ca = pytest.importorskip("compas_assembly.datastructures")
    from compas.geometry import Box, Frame

    a = ca.Assembly(name="compas stack")
    for k in range(4):
        frame = Frame([0, 0, 0.2 + 0.4 * k], [1, 0, 0], [0, 1, 0])
        a.add_block(ca.Block.from_shape(Box(0.8, 0.5, 0.4, frame=frame)), is_support=k == 0)
    return str(compas.json_dumps(a)).encode()


def _ifc_site() -> bytes:
    pytest.importorskip("ifcopenshell")
    from design_files import ifc_site

    # Without the precast unit: it loads as one element (tests/planner/formats/test_ifc.py),
    # but P_seq does not place it yet (clear_element rows; issue 23's item 5, other work).
    return str(ifc_site(unit=False).m.to_string()).encode()


@pytest.mark.slow  # two uploads, two plans without motions and their reviews: about 40 s
@pytest.mark.parametrize(
    ("filename", "make", "elements"), [("stack.json", _compas_stack, 4), ("site.ifc", _ifc_site, 4)]
)
def test_compas_and_ifc_upload_plan_review(
    server: LiveApp, page: Any, filename: str, make: Any, elements: int
) -> None:
    import re

    from frontend_helpers import wait_job

    page.goto(server.url + "/upload")
    _drop(page, filename, make())
    page.locator("#design").wait_for()
    design = int(page.locator("#design").get_attribute("data-design") or 0)
    assert f"elements\n{elements}" in page.locator("#design").inner_text().lower()
    with server.client() as c:
        r = c.post("/api/jobs", json={"design_id": design, "params": {"paths": False}})
        assert r.status_code == 201, r.text
        job = int(r.json()["id"])
        done = wait_job(c, job)
        assert done["status"] == "succeeded", done
        plan = c.get(f"/api/jobs/{job}/plan").json()
    assert plan["summary"]["parts_placed"] == plan["summary"]["parts_total"]
    page.goto(f"{server.url}/viser/jobs/{job}/")
    page.get_by_text(re.compile(rf"{elements} elements · \d+ steps")).wait_for()
