"""Live review: what a running job's event stream says, folded into one status.

The review follows the same stream as the job page (``GET /api/jobs/{id}/events``): each
``subgoal_solved`` names the steps just stored (the scene then reads them from the plan's steps
endpoint), ``subgoal_started`` and ``horizon`` give the current n_h, ``set_aside`` the parts the
planner gave up on. The stream does not say which part a subgoal is trying; the scene shows the
candidates instead — unplaced parts that rest on the ground or on a placed part — unless an
event names them (``elements`` or ``candidates`` on ``subgoal_started``).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from planner.events import (
    BACKTRACK,
    HORIZON,
    SET_ASIDE,
    STARTED,
    SUBGOAL_FAILED,
    SUBGOAL_SOLVED,
    SUBGOAL_STARTED,
)

#: Job statuses after which nothing changes.
FINAL = frozenset({"succeeded", "failed", "cancelled"})


@dataclass
class SubgoalTime:
    """One finished subgoal of the run: index, wall seconds, whether it was solved, n_h."""

    subgoal: int
    seconds: float
    solved: bool
    n_h: int | None


@dataclass
class LiveStatus:
    """A job's state as its events tell it (fold events in with :meth:`apply`)."""

    status: str = "queued"
    placed: int = 0
    total: int = 0
    subgoal: int | None = None
    n_h: int | None = None
    attempting: tuple[str, ...] = ()
    set_aside: dict[str, str] = field(default_factory=dict)
    """Each part not placed (so far) → why, in the panel's words (:func:`failure_text`)."""
    outcome: str | None = None
    """The finished job's outcome in words (the API's, planner/outcome.py), None before."""
    last_failure: str | None = None
    estimate_left: float | None = None
    subgoals: list[SubgoalTime] = field(default_factory=list)
    solved_steps: int = 0
    last_seq: int = 0
    undo_from: int | None = None
    """The run went back: the steps from this one on are undone (the review drops them)."""

    @property
    def final(self) -> bool:
        """The job has ended."""
        return self.status in FINAL

    def apply(self, seq: int, kind: str, data: Mapping[str, Any]) -> bool:
        """Fold one event in; returns True when it announced new plan steps (or undid some:
        see :attr:`undo_from`).

        The engine's events (:mod:`planner.events`) and the service's own (``job_*``,
        ``progress``) are read key by key and leniently: a stream may come from another engine
        or version, and one event the review cannot read must not stop it."""
        self.last_seq = max(self.last_seq, seq)
        new_steps = False
        if kind == "job_started":
            self.status = "running"
        elif kind == STARTED:
            self.total = int(data.get("parts_total", self.total) or self.total)
            self.placed = int(data.get("parts_placed", self.placed) or 0)
        elif kind == SUBGOAL_STARTED:
            self.status = "running"
            self.subgoal = _int(data.get("subgoal"), self.subgoal)
            self.n_h = _int(data.get("n_h"), self.n_h)
            named = data.get("elements") or data.get("candidates") or ()
            self.attempting = tuple(str(e) for e in named)
        elif kind == SUBGOAL_SOLVED:
            placed = data.get("parts_placed", data.get("placed"))
            self.placed = _int(placed, self.placed) or 0
            self.estimate_left = _float(data.get("estimate_left"))
            steps = data.get("steps") or []
            self.solved_steps += len(steps)
            new_steps = True
            self._subgoal_time(data, solved=True)
            self.attempting = ()
        elif kind == SUBGOAL_FAILED:
            self.last_failure = str(data.get("reason") or "") or None
            self._subgoal_time(data, solved=False)
        elif kind == BACKTRACK:
            keep = _int(data.get("keep"), None)
            if keep is not None:
                self.placed = min(self.placed, keep)
                self.undo_from = keep if self.undo_from is None else min(self.undo_from, keep)
                new_steps = True
            for e in data.get("elements") or ():
                self.set_aside.pop(str(e), None)
        elif kind == HORIZON:
            self.n_h = _int(data.get("n_h"), self.n_h)
        elif kind == SET_ASIDE:
            from frontend._text import failure_text  # the words' module reads this one

            for f in data.get("failures") or []:
                if isinstance(f, Mapping):
                    self.set_aside[str(f.get("element"))] = failure_text(f)
        elif kind == "progress":
            self.placed = _int(data.get("parts_placed", data.get("placed")), self.placed) or 0
        elif kind == "job_requeued":
            self.status = "queued"
        elif kind == "job_finished":
            self.status = str(data.get("status") or self.status)
            self.attempting = ()
        return new_steps

    def _subgoal_time(self, data: Mapping[str, Any], solved: bool) -> None:
        seconds = _float(data.get("seconds"))
        index = _int(data.get("subgoal"), len(self.subgoals))
        if seconds is not None and index is not None:
            self.subgoals.append(SubgoalTime(index, seconds, solved, _int(data.get("n_h"), None)))


def candidates(
    neighbors: Mapping[str, Iterable[str]],
    supports: Collection[str],
    placed: Collection[str],
    excluded: Collection[str] = (),
) -> list[str]:
    """Unplaced parts that could go next: supports, or parts touching a placed one.

    ``excluded`` (the parts set aside) are left out.
    """
    done = set(placed)
    skip = done | set(excluded)
    out = []
    for e, nb in neighbors.items():
        if e in skip:
            continue
        if e in supports or any(n in done for n in nb):
            out.append(e)
    return sorted(out)


def _int(value: Any, default: int | None) -> int | None:
    if isinstance(value, bool):
        return default
    if isinstance(value, int):
        return value
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return default


def _float(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value)
