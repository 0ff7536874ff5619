"""The shared bound interface: deadlines, cancel tokens, frozen results."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from planner import deadline
from planner.bounds import BoundResult, BoundStatus
from planner.deadline import CancelToken, Deadline


def test_deadline_counts_down_and_expires(monkeypatch: pytest.MonkeyPatch) -> None:
    # The deadlines' monotonic clock, driven by the test: 60 ms pass when it says so.
    now = [1000.0]
    monkeypatch.setattr(deadline, "time", SimpleNamespace(monotonic=lambda: now[0]))
    d = Deadline.after(0.05)
    assert not d.expired() and 0 < d.remaining() <= 0.05
    now[0] += 0.06
    assert d.expired() and d.remaining() == 0.0


def test_never_only_stops_for_the_token() -> None:
    token = CancelToken()
    d = Deadline.never(token)
    assert not d.expired() and d.remaining() == float("inf")
    token.cancel()
    assert d.expired() and d.cancelled and d.remaining() == 0.0


def test_results_are_frozen_values() -> None:
    r = BoundResult("seq", BoundStatus.FEASIBLE, configurations={"a": np.zeros((3, 2))})
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.status = BoundStatus.INFEASIBLE  # type: ignore[misc]
    assert r.feasible
    final = r.final_configuration()
    assert final is not None and final["a"].shape == (2,)
    assert BoundResult("seq", BoundStatus.TIMEOUT).final_configuration() is None
