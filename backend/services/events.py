"""Appending a job's events: ``seq`` counts per job and comes from the job row.

Taking the next numbers with ``UPDATE jobs SET last_event_seq = last_event_seq + n`` locks the
job row until commit, so two writers of one job (its supervisor, a cancel request) commit their
events in the order of their numbers, and a stream that has read up to ``seq`` never misses an
earlier one that commits later.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

from sqlalchemy import update
from sqlalchemy.orm import Session

from backend.store.models import Job, JobEvent, utcnow


def append_events(session: Session, job_id: int, events: Sequence[dict[str, Any]]) -> int:
    """Store ``events`` (each with a ``type``) for ``job_id``; returns the last seq given."""
    if not events:
        return 0
    last = session.execute(
        update(Job)
        .where(Job.id == job_id)
        .values(last_event_seq=Job.last_event_seq + len(events))
        .returning(Job.last_event_seq)
    ).scalar_one()
    now = utcnow()
    first = last - len(events) + 1
    session.add_all(
        JobEvent(
            job_id=job_id,
            seq=first + i,
            type=str(ev.get("type", "event"))[:40],
            data=json.dumps(ev, separators=(",", ":"), allow_nan=False, default=str),
            created_at=now,
        )
        for i, ev in enumerate(events)
    )
    return int(last)
