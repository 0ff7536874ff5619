"""The construction sequence as CSV: one row per step, in order.

The columns are those of the service's ``/api/jobs/{id}/plan/sequence.csv``, so a file
exported by ``montage export --format csv`` and one downloaded from the API read the same.

Steps and subgoals are numbered from 1, as people read them on every page and in the report;
the plan file's ``order`` and ``subgoal`` are the same numbers from 0.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Iterator

from planner.plan import PlanStep

#: The bounds whose wall time gets a column, in the order of the paper (§IV), with the way-in
#: look-ahead of the search (:mod:`planner.bounds.wayin`) after P_stab.
BOUNDS = ("stab", "wayin", "pose", "seq", "full", "rrt")

CSV_COLUMNS = [
    "step",
    "element",
    "subgoal",
    "agents",
    "duration_s",
    "psi",
    "stable",
    "needs_support",
    "support_parts",
    "restarts",
    "used_rrt",
    *(f"{b}_s" for b in BOUNDS),
]


#: What a spreadsheet reads as the start of a formula (OWASP's list of CSV injection).
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def csv_text(value: str) -> str:
    """A text cell a spreadsheet shows as text: one that would start a formula gets a ``'``;
    line breaks become spaces (the writer's ``\\n`` lines leave a ``\\r`` unquoted)."""
    value = "'" + value if value.startswith(FORMULA_START) else value
    return value.replace("\r", " ").replace("\n", " ")


def sequence_row(step: PlanStep) -> list[object]:
    """The CSV row of one step, in the order of :data:`CSV_COLUMNS`."""
    seconds = dict.fromkeys(BOUNDS, 0.0)
    for t in step.timings:
        seconds[t.bound] += t.seconds
    agents = sorted({a.agent for a in step.actions})
    # Ids and agent names come from files; numbers stay numbers (ψ is often negative).
    return [
        step.order + 1,
        csv_text(step.element),
        step.subgoal + 1,
        csv_text(" ".join(agents)),
        round(step.duration, 6),
        "" if step.psi is None else step.psi,
        "" if step.stable is None else step.stable,
        step.needs_support,
        csv_text(" ".join(step.support_parts)),
        step.restarts,
        step.used_rrt,
        *(round(v, 6) for v in seconds.values()),
    ]


def sequence_csv(steps: Iterable[PlanStep], *, header: bool = True) -> Iterator[str]:
    """The CSV text in chunks: the header line (unless ``header`` is false), then one per step."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    if header:
        writer.writerow(CSV_COLUMNS)
        yield _take(buf)
    for step in steps:
        writer.writerow(sequence_row(step))
        yield _take(buf)


def _take(buf: io.StringIO) -> str:
    text = buf.getvalue()
    buf.seek(0)
    buf.truncate()
    return text
