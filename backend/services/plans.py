"""Plans for the API: the ``montage.plan/1`` document, its steps in pages, the sequence as CSV.

A finished job has a stored plan header; a job still running (or one that failed or was
cancelled part-way) has only its steps, and its plan is the partial plan made of them, with a
summary of what is known. Steps are kept as JSON text and spliced into the document unparsed.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterator
from typing import Any

from pydantic import ValidationError
from sqlalchemy import func, select

from backend.schemas.plans import StepsPublic
from backend.services import owned
from backend.services.jobs import outcome
from backend.services.runstate import run_state
from backend.store import Store
from backend.store import models as m
from planner.export.sequence import CSV_COLUMNS, sequence_row
from planner.plan import PLAN_FORMAT, Plan, PlanStep

#: Plan status of a job that has no stored plan yet, by job status.
PARTIAL_STATUS = {
    m.QUEUED: "partial",
    m.RUNNING: "partial",
    m.SUCCEEDED: "partial",
    m.FAILED: "failed",
    m.CANCELLED: "cancelled",
}


def _partial_header(
    job: m.Job, design: m.Design, steps: list[str], run: dict[str, Any]
) -> dict[str, Any]:
    end = job.finished_at or m.utcnow()
    seconds = (end - job.started_at).total_seconds() if job.started_at else 0.0
    durations = [float(json.loads(t).get("duration", 0.0)) for t in steps]
    return {
        "format": PLAN_FORMAT,
        "design_name": design.name,
        "design_hash": design.content_hash,
        "parameters": dict(job.params),
        "robots": {},
        "summary": {
            **run,
            "parts_total": design.elements,
            "parts_placed": len(steps),
            "planning_seconds": round(max(seconds, 0.0), 3),
            "construction_seconds": round(sum(durations), 6),
        },
        "status": PARTIAL_STATUS.get(job.status, "partial"),
    }


def _derived(header: dict[str, Any], job: m.Job) -> dict[str, Any]:
    """The header with the fields derived from it (the outcome, each failure's diagnosis, the
    grouped diagnoses) made afresh, whenever and by whichever version it was stored; the
    outcome is the job's (null while it is queued or running), so the two read the same."""
    try:
        plan = Plan.model_validate({**header, "steps": []})
    except ValidationError:
        return header  # not this version's plan: served as it was stored
    out = plan.model_dump(mode="json", exclude={"steps"})
    done = outcome(job)
    out["outcome"] = None if done is None else done.model_dump(mode="json")
    return out


class PlanService:
    """Read a job's plan."""

    def __init__(self, store: Store) -> None:
        self.store = store

    def document(self, account_id: int, job_id: int) -> str:
        """The plan as ``montage.plan/1`` JSON text (partial while the job runs)."""
        with self.store.read() as s:
            job = owned(s, m.Job, job_id, account_id)
            steps = list(
                s.scalars(
                    select(m.PlanStep.data)
                    .where(m.PlanStep.job_id == job_id)
                    .order_by(m.PlanStep.order)
                ).all()
            )
            stored = s.get(m.Plan, job_id)
            if stored is not None:
                header = dict(stored.header)
            else:
                design = s.get(m.Design, job.design_id)
                assert design is not None, "a job's design exists"
                header = _partial_header(job, design, steps, run_state(s, job_id, steps))
            header = _derived(header, job)
        header.pop("steps", None)
        head = json.dumps(header, separators=(",", ":"), allow_nan=False)
        return head[:-1] + ',"steps":[' + ",".join(steps) + "]}"

    def steps(
        self,
        account_id: int,
        job_id: int,
        *,
        offset: int = 0,
        limit: int = 50,
        trajectories: bool = True,
    ) -> StepsPublic:
        """A page of the plan's steps; ``trajectories=False`` leaves out the sampled motions."""
        with self.store.read() as s:
            owned(s, m.Job, job_id, account_id)
            count = s.scalar(select(func.count()).where(m.PlanStep.job_id == job_id)) or 0
            texts = s.scalars(
                select(m.PlanStep.data)
                .where(m.PlanStep.job_id == job_id)
                .order_by(m.PlanStep.order)
                .offset(offset)
                .limit(limit)
            ).all()
        data = [PlanStep.model_validate_json(t) for t in texts]
        if not trajectories:
            data = [st.model_copy(update={"trajectories": []}) for st in data]
        return StepsPublic(data=data, count=count)

    def sequence_csv(self, account_id: int, job_id: int) -> Iterator[str]:
        """The construction sequence, one CSV row per step (checked for ownership first)."""
        with self.store.read() as s:
            owned(s, m.Job, job_id, account_id)
        return self._csv_rows(job_id)

    def _csv_rows(self, job_id: int, page: int = 200) -> Iterator[str]:
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(CSV_COLUMNS)
        yield buf.getvalue()
        after = -1
        while True:
            with self.store.read() as s:
                texts = s.scalars(
                    select(m.PlanStep.data)
                    .where(m.PlanStep.job_id == job_id, m.PlanStep.order > after)
                    .order_by(m.PlanStep.order)
                    .limit(page)
                ).all()
            if not texts:
                return
            buf.seek(0)
            buf.truncate()
            for text in texts:
                st = PlanStep.model_validate_json(text)
                after = st.order
                # The exporter's row: the API's CSV and ``montage export`` agree column by column.
                writer.writerow(sequence_row(st))
            yield buf.getvalue()
