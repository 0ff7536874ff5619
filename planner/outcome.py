"""What happened, in one vocabulary: the outcome of a plan (and of the job that makes it).

Five outcomes, the same words on every page, in the API, the CLI, the report and the exports:

- ``complete``: every part placed, each standing on its own after its step;
- ``complete_with_supports`` ("complete with temporary supports"): every part placed, some
  held or shored until later parts lock them in;
- ``partial`` ("partial — 156 of 184 placed"): some parts placed, not all, whatever stopped
  the run (a part no bound could place, the time limit);
- ``failed``: no part placed, or the job itself failed;
- ``cancelled``: a person stopped the run.

A plan that places fewer parts than the design has is never complete, so never a success,
whichever status the run gave it. This module owns the words; every other module asks it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import BaseModel, ConfigDict, Field

if TYPE_CHECKING:
    from planner.plan import Plan

OutcomeKind = Literal["complete", "complete_with_supports", "partial", "failed", "cancelled"]

#: Each outcome as a person reads it (the first words of :attr:`Outcome.words`).
LABELS: dict[str, str] = {
    "complete": "complete",
    "complete_with_supports": "complete with temporary supports",
    "partial": "partial",
    "failed": "failed",
    "cancelled": "cancelled",
}

#: The outcomes that are a success: ``montage plan`` exits 0 for these only.
SUCCESSES: frozenset[str] = frozenset({"complete", "complete_with_supports"})


class Outcome(BaseModel):
    """The outcome of a plan, with the counts its words say."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: OutcomeKind = Field(
        description="complete, complete_with_supports, partial, failed or cancelled."
    )
    label: str = Field(
        description="The kind as a person reads it: 'complete with temporary supports'."
    )
    words: str = Field(description="The outcome in words: 'partial — 156 of 184 placed'.")
    placed: int = Field(ge=0, description="Parts placed.")
    total: int = Field(ge=0, description="Parts of the design.")
    supports: int = Field(default=0, ge=0, description="Parts that need temporary support.")

    @property
    def success(self) -> bool:
        """Every part placed (with or without temporary supports)."""
        return self.kind in SUCCESSES


def outcome_of(
    status: str, placed: int, total: int, supports: int = 0, *, job_failed: bool = False
) -> Outcome:
    """The outcome of a run whose plan has ``status`` (``complete``, ``partial``, ``failed``
    or ``cancelled``) and placed ``placed`` of ``total`` parts, ``supports`` of them needing
    temporary support; ``job_failed``: the job around it failed (a crash, a bad input)."""
    kind: OutcomeKind
    if status == "cancelled":
        kind = "cancelled"
    elif job_failed or placed <= 0 < total or (status == "failed" and placed == 0):
        kind = "failed"
    elif placed < total or status != "complete":
        kind = "partial"
    else:
        kind = "complete_with_supports" if supports else "complete"
    label = LABELS[kind]
    words = f"{label} — {placed} of {total} placed"
    if supports:
        words += f", {supports} {'needs' if supports == 1 else 'need'} temporary support"
    return Outcome(
        kind=kind, label=label, words=words, placed=placed, total=total, supports=supports
    )


def plan_outcome(plan: Plan, *, job_failed: bool = False) -> Outcome:
    """The outcome of ``plan`` (see :func:`outcome_of`)."""
    s = plan.summary
    return outcome_of(
        plan.status,
        len(plan.steps) if plan.steps else s.parts_placed,
        s.parts_total,
        len(s.needs_support),
        job_failed=job_failed,
    )


def job_outcome(
    state: str, plan_status: str | None, placed: int, total: int, supports: int = 0
) -> Outcome | None:
    """The outcome of a service job in ``state`` (queued, running, succeeded, failed,
    cancelled) whose plan, if stored, has ``plan_status``; None while it is queued or running
    (its state says that)."""
    if state in ("queued", "running"):
        return None
    if state == "cancelled":
        return outcome_of("cancelled", placed, total, supports)
    if plan_status is None:
        return outcome_of("failed", placed, total, supports, job_failed=True)
    return outcome_of(plan_status, placed, total, supports)
