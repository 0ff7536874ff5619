"""When a solver must stop: a monotonic-clock instant and a cancel token.

Every solver of the planner takes a :class:`Deadline` — the bounds, the search, the horizon,
the statics — and checks it between its steps; the worker cancels a run through its
:class:`CancelToken`. One type for all of them, so that a deadline handed down from the run to
an LP is the same value, cancel token included.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass


class CancelToken:
    """A flag a worker sets to stop a running solver (thread-safe)."""

    def __init__(self) -> None:
        """A token that is not cancelled."""
        self._event = threading.Event()

    def cancel(self) -> None:
        """Ask every solver that watches this token to stop."""
        self._event.set()

    @property
    def cancelled(self) -> bool:
        """True once :meth:`cancel` was called."""
        return self._event.is_set()


@dataclass(frozen=True)
class Deadline:
    """When a solver must stop: a monotonic-clock instant and an optional cancel token.

    Attributes:
        at: ``time.monotonic()`` value after which the solver stops (inf: never).
        token: a cancel token, or None.
    """

    at: float = math.inf
    token: CancelToken | None = None

    @classmethod
    def after(cls, seconds: float, token: CancelToken | None = None) -> Deadline:
        """A deadline ``seconds`` from now."""
        return cls(time.monotonic() + seconds, token)

    @classmethod
    def never(cls, token: CancelToken | None = None) -> Deadline:
        """No time limit (only the token, if any)."""
        return cls(math.inf, token)

    def remaining(self) -> float:
        """Seconds left (0 when expired or cancelled)."""
        if self.cancelled:
            return 0.0
        return max(0.0, self.at - time.monotonic())

    @property
    def cancelled(self) -> bool:
        """The token was cancelled."""
        return self.token is not None and self.token.cancelled

    def expired(self) -> bool:
        """The time is up or the token was cancelled."""
        return self.cancelled or time.monotonic() >= self.at
