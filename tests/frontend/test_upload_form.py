"""The upload page's parameter fields are the design parameter set (planner/formats/params.py),
by the same names, so the page, the CLI and the API cannot drift apart."""

from __future__ import annotations

import re

from frontend_helpers import REPO

from planner.formats.params import TOLERANCE_FIELDS, DesignParams

UPLOAD_JS = REPO / "frontend" / "static" / "upload.js"


def _names(block: str) -> list[str]:
    """The first string of each ``[name, label, ...]`` row of a JS array ``const BLOCK = [...]``."""
    text = UPLOAD_JS.read_text(encoding="utf-8")
    m = re.search(rf"const {block} = \[(.*?)\n\];", text, re.S)
    assert m, block
    return re.findall(r'^\s*\["([a-z_]+)"', m.group(1), re.M)


def test_the_form_has_every_parameter_and_no_other() -> None:
    params, tolerances = _names("PARAMS"), _names("TOLERANCES")
    assert len(set(params + tolerances)) == len(params + tolerances)
    assert set(params) | set(tolerances) == set(DesignParams.model_fields)
    assert set(tolerances) == set(TOLERANCE_FIELDS)


def test_the_choices_are_the_model_s() -> None:
    text = UPLOAD_JS.read_text(encoding="utf-8")
    for name in ("overlaps", "up_axis", "contacts"):
        m = re.search(rf"  {name}: \[(.*?)\],\n", text)
        assert m, name
        shown = re.findall(r'\["([a-z]+)", ', m.group(1))
        schema = DesignParams.model_json_schema()["properties"][name]
        assert sorted(shown) == sorted(schema["enum"]) and shown[0] == schema["default"], name
