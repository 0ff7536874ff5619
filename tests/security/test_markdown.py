"""Findings 2 and 3 at the level of the text: every markdown the review writes, rendered by a
CommonMark parser that lets raw HTML through (as viser's does), holds no tag from user text.

The sinks are the review panel's builders (frontend/_text.py) and the helpers every other
text of frontend/ goes through; the Chromium test (test_review_xss.py) runs the same payloads
through the live review.
"""

from __future__ import annotations

import html
import inspect
import re

import pytest
from frontend_helpers import make_step
from markdown_it import MarkdownIt

from frontend import _text as T
from frontend._live import LiveStatus
from frontend._markdown import md_code, md_text

PAYLOADS = [
    '<iframe srcdoc="<script>alert(1)</script>"></iframe>',
    "`<img src=x onerror=alert(1)>`",
    "``<img src=x onerror=alert(1)>``",
    "a`b",
    "`",
    "x\n\n<svg onload=alert(1)>",
    "x\r\n\r\n<svg onload=alert(1)>",
    "[link](javascript:alert(1))",
    "**bold** _em_ # head",
    "&lt;iframe&gt;",
    "<!-- c -->",
    "\\`<b>x</b>",
]
_MD = MarkdownIt("commonmark", {"html": True})
_TAG = re.compile(r"<(?!/?(p|code|strong|em|br|sub)\b)[a-zA-Z!/]")


def _render(markdown: str) -> str:
    return str(_MD.render(markdown))


def _safe(markdown: str, payload: str) -> None:
    out = _render(markdown)
    assert not _TAG.search(out), (payload, markdown, out)
    assert "javascript:" not in out or "href" not in out, out
    # The payload is there, as text (line breaks shown as spaces).
    text = html.unescape(re.sub(r"<[^>]+>", "", out))
    flat = re.sub(r"\s+", " ", payload).strip()
    assert re.sub(r"\s+", " ", text).find(flat) >= 0, (payload, text)


@pytest.mark.parametrize("payload", PAYLOADS)
def test_md_text_and_md_code_keep_any_text_literal(payload: str) -> None:
    _safe(md_text(payload), payload)
    _safe(md_code(payload), payload)
    _safe(f"**{md_text(payload)}** · element {md_code(payload)}", payload)


@pytest.mark.parametrize("payload", PAYLOADS)
def test_every_panel_text_escapes_what_users_wrote(payload: str) -> None:
    step = make_step(0, payload, needs_support=True)
    step = step.model_copy(update={"support_note": payload, "support_parts": [payload, "b"]})
    live = LiveStatus(status="running", total=3, attempting=(payload,), set_aside={})
    failure = {"element": payload, "bound": "seq", "reason": payload}
    texts = {
        "step_text": T.step_text(step, payload),
        "element_text": T.element_text(payload, step, 0, None, payload),
        "element_text (set aside)": T.element_text(payload, None, 0, payload, payload),
        "live_text": T.live_text(live, payload),
        "failure_text": T.failure_text(failure),
        "element_text (not placed)": T.element_text(payload, None, 0, T.failure_text(failure)),
    }
    for name, markdown in texts.items():
        out = _render(markdown)
        assert not _TAG.search(out), (name, payload, out)


def test_the_walk_covers_every_builder_of_the_panel() -> None:
    builders = {
        n
        for n, f in inspect.getmembers(T, inspect.isfunction)
        if f.__module__ == T.__name__ and n.endswith("_text")
    }
    # These take no user text (numbers and fixed words only).
    assert builders - {"step_text", "element_text", "live_text", "failure_text"} == {
        "seconds_text",
        "position_text",
        "legend_text",
    }
