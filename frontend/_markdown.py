"""Text from users (design names, element ids, notes, problems) made safe for viser's markdown.

viser renders markdown with CommonMark and lets raw HTML through unsanitised, so a name like
``<img src=x onerror=…>`` or an id with a backtick that closes a code span would run script in
Montage's origin. Every text of ``frontend/`` that comes from a user goes through
:func:`md_text` (running text) or :func:`md_code` (an id shown as code); the strings the
review writes itself stay plain markdown.
"""

from __future__ import annotations

import re

#: The punctuation that starts an inline construct (code, emphasis, links and images, strike,
#: tables, headings) or an escape; ``<``, ``>`` and ``&`` become entities. The rest (``:``,
#: ``(``, ``,`` …) starts nothing inline and stays readable in the source.
_PUNCT = re.compile(r"([\\`*_\[\]!~|#])")
#: Line breaks and other control characters: a blank line would end the paragraph (and a code
#: span with it), so they become spaces.
_CONTROL = re.compile(r"[\x00-\x1f\x7f\u2028\u2029]")
_ENTITIES = {"&": "&amp;", "<": "&lt;", ">": "&gt;"}


def md_text(value: object) -> str:
    """``value`` as literal text inside markdown: no HTML, no emphasis, links or code."""
    text = _CONTROL.sub(" ", str(value))
    text = _PUNCT.sub(r"\\\1", text)
    return "".join(_ENTITIES.get(c, c) for c in text)


def md_code(value: object) -> str:
    """``value`` as an inline code span that no backtick in it can close.

    CommonMark ends a code span only at a backtick run of the opening's length, and shows its
    content literally (no HTML), so the fence is one backtick longer than the longest run in
    the text, padded with spaces when the text starts or ends with one.
    """
    text = _CONTROL.sub(" ", str(value))
    runs = [len(r) for r in re.findall(r"`+", text)]
    fence = "`" * (max(runs, default=0) + 1)
    if text.startswith("`") or text.endswith("`") or not text.strip():
        text = f" {text} "
    return f"{fence}{text}{fence}"


__all__ = ["md_code", "md_text"]


class Markdown(str):
    """Markdown the review wrote itself from escaped parts (:func:`md_text`, :func:`md_code`):
    a function that takes either shows it as it is, and escapes a plain ``str``."""


def md_or_text(value: str) -> str:
    """``value`` as it is when it is :class:`Markdown`, else as literal text (:func:`md_text`)."""
    return value if isinstance(value, Markdown) else md_text(value)
