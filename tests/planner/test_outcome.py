"""The one outcome vocabulary: complete, with temporary supports, partial, failed, cancelled."""

from __future__ import annotations

import pytest

from planner.outcome import job_outcome, outcome_of


@pytest.mark.parametrize(
    ("status", "placed", "total", "supports", "kind", "words"),
    [
        ("complete", 52, 52, 0, "complete", "complete — 52 of 52 placed"),
        (
            "complete",
            15,
            15,
            6,
            "complete_with_supports",
            "complete with temporary supports — 15 of 15 placed, 6 need temporary support",
        ),
        ("partial", 156, 184, 0, "partial", "partial — 156 of 184 placed"),
        # The engine said "failed" (nothing more could be set aside) after placing one part:
        # for people that is a partial plan, never a success.
        ("failed", 1, 3, 0, "partial", "partial — 1 of 3 placed"),
        ("failed", 0, 2, 0, "failed", "failed — 0 of 2 placed"),
        ("cancelled", 12, 40, 0, "cancelled", "cancelled — 12 of 40 placed"),
        # A plan that says complete but places fewer parts than the design has is partial.
        ("complete", 39, 40, 0, "partial", "partial — 39 of 40 placed"),
    ],
)
def test_outcome_words(
    status: str, placed: int, total: int, supports: int, kind: str, words: str
) -> None:
    out = outcome_of(status, placed, total, supports)
    assert (out.kind, out.words) == (kind, words)
    assert out.success == (kind in ("complete", "complete_with_supports"))


def test_a_job_reads_its_state_until_it_ends() -> None:
    assert job_outcome("running", None, 3, 40) is None
    assert job_outcome("queued", None, 0, 40) is None
    assert job_outcome("succeeded", "partial", 156, 184).words == "partial — 156 of 184 placed"  # type: ignore[union-attr]
    crashed = job_outcome("failed", None, 7, 40)
    assert crashed is not None and crashed.kind == "failed"
    stopped = job_outcome("cancelled", None, 7, 40)
    assert stopped is not None and stopped.words == "cancelled — 7 of 40 placed"
