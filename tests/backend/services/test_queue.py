"""The job table as a queue: atomic claims, lease fencing, reaping, attempts, idempotent steps."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from backend_helpers import Clock, claim_in_processes, make_settings, queued_jobs, step

from backend.errors import ConflictError, NotFoundError, TooManyJobsError
from backend.jobs.executor import owner_gone, worker_name
from backend.jobs.supervisor import resume_plan
from backend.schemas.jobs import JobCreate
from backend.services.accounts import AccountService
from backend.services.plans import PlanService
from backend.services.queue import JobQueue
from backend.services.runstate import replay
from backend.store import Store


@pytest.mark.slow  # four processes: 3.5 s
def test_four_processes_claim_each_job_exactly_once(store: Store, tmp_path: Path) -> None:
    settings = make_settings(tmp_path, max_active_jobs=10_000)
    _, _, ids = queued_jobs(store, settings, jobs=120)
    claimed = claim_in_processes(store.url)
    assert sorted(claimed) == sorted(ids)  # every job once, none twice


def test_an_expired_lease_is_reaped_and_the_old_owner_is_fenced_off(
    store: Store, tmp_path: Path, clock: Clock
) -> None:
    settings = make_settings(tmp_path, lease_seconds=60, heartbeat_seconds=1)
    q = JobQueue(store, settings)
    _, service, (job_id,) = queued_jobs(store, settings)
    first = q.claim_next("worker-a")
    assert first is not None and first.attempt == 1
    assert q.claim_next("worker-b") is None  # nothing else queued
    clock.advance(settings.lease_seconds + 1)  # worker-a sent no heartbeat for a lease
    assert q.reap() == [job_id]
    second = q.claim_next("worker-b")
    assert second is not None and second.attempt == 2
    # worker-a comes back from a long pause: nothing it writes lands.
    assert not q.record(first, [{"type": "progress"}], [step(0, 0, "x")]).held
    assert not q.finish(first, "succeeded")
    assert q.record(second, [], [step(0, 0, "r0c0")]).held
    assert q.finish(second, "succeeded")
    job = service.get(service_account(store), job_id)
    assert job.status == "succeeded" and job.progress.placed == 1 and job.attempts == 2


def service_account(store: Store) -> int:
    return AccountService(store).ensure("alice")


def test_steps_are_stored_once_however_often_they_are_reported(
    store: Store, tmp_path: Path
) -> None:
    settings = make_settings(tmp_path)
    q = JobQueue(store, settings)
    queued_jobs(store, settings)
    claim = q.claim_next("w")
    assert claim is not None
    steps = [step(0, 0, "r0c0"), step(1, 0, "r0c1")]
    assert q.record(claim, [{"type": "subgoal_solved"}], steps).held
    assert q.record(claim, [{"type": "subgoal_solved"}], steps[:1]).held
    inp = q.job_input(claim)
    assert len(inp.steps) == 2 and inp.elements == 2


def test_a_job_that_keeps_crashing_fails_after_max_attempts(store: Store, tmp_path: Path) -> None:
    settings = make_settings(tmp_path, max_attempts=3)
    q = JobQueue(store, settings)
    account, service, (job_id,) = queued_jobs(store, settings)
    outcomes = []
    for _ in range(3):
        claim = q.claim_next("w")
        assert claim is not None
        outcomes.append(q.release(claim, "the planning process ended with signal SIGKILL"))
    assert outcomes == ["queued", "queued", "failed"]
    job = service.get(account, job_id)
    assert job.status == "failed" and job.error is not None
    assert job.error["code"] == "attempts-exhausted" and "SIGKILL" in job.error["detail"]
    # A clean shutdown gives the job back without using up an attempt.
    _, _, (other,) = queued_jobs(store, settings)
    claim = q.claim_next("w")
    assert claim is not None and claim.job_id == other
    assert q.release(claim, "the worker stopped", count_attempt=False) == "queued"
    assert service.get(account, other).attempts == 0


def test_cancel_a_queued_job_at_once_and_a_running_one_through_its_lease(
    store: Store, tmp_path: Path
) -> None:
    settings = make_settings(tmp_path)
    q = JobQueue(store, settings)
    account, service, (a, b) = queued_jobs(store, settings, jobs=2)
    claim = q.claim_next("w")
    assert claim is not None and claim.job_id == a
    assert service.cancel(account, b).status == "cancelled"
    assert service.cancel(account, b).status == "cancelled"  # idempotent
    running = service.cancel(account, a)
    assert running.status == "running" and running.cancel_requested
    assert q.record(claim, []).cancel
    q.finish(claim, "cancelled")
    done = service.get(account, a)
    assert done.status == "cancelled"
    _, _, (c,) = queued_jobs(store, settings)
    claim = q.claim_next("w")
    assert claim is not None
    q.finish(claim, "succeeded")
    with pytest.raises(ConflictError):
        service.cancel(account, c)


def test_the_active_job_limit_and_ownership(store: Store, tmp_path: Path) -> None:
    settings = make_settings(tmp_path, max_active_jobs=2)
    account, service, (a, _b) = queued_jobs(store, settings, jobs=2)
    design_id = service.get(account, a).design_id
    with pytest.raises(TooManyJobsError):
        service.create(account, JobCreate(design_id=design_id))
    service.cancel(account, a)
    service.create(account, JobCreate(design_id=design_id))  # room again
    bob = AccountService(store).ensure("bob")
    with pytest.raises(NotFoundError):
        service.get(bob, a)
    with pytest.raises(NotFoundError):
        service.create(bob, JobCreate(design_id=design_id))


def test_event_numbers_count_per_job_without_gaps(store: Store, tmp_path: Path) -> None:
    settings = make_settings(tmp_path)
    q = JobQueue(store, settings)
    account, service, (a,) = queued_jobs(store, settings)
    claim = q.claim_next("w")
    assert claim is not None
    for i in range(5):
        q.record(claim, [{"type": "progress", "i": i}, {"type": "horizon", "n_h": 2}])
    q.finish(claim, "succeeded")
    events, over = service.events_after(account, a, 0)
    assert [e.seq for e in events] == list(range(1, 14)) and over
    assert [e.type for e in events][:2] == ["job_queued", "job_started"]
    assert events[-1].type == "job_finished"
    later, over = service.events_after(account, a, 10)
    assert [e.seq for e in later] == [11, 12, 13] and over
    assert service.get(account, a).progress.n_h == 2


def test_a_dead_local_worker_is_reaped_before_its_lease_expires(
    store: Store, tmp_path: Path, clock: Clock
) -> None:
    settings = make_settings(tmp_path, lease_seconds=600, heartbeat_seconds=60)
    q = JobQueue(store, settings)
    _, _, (job_id,) = queued_jobs(store, settings)
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    owner = f"{socket.gethostname()}:{dead.stdout.strip()}:w0:abcdef"
    assert owner_gone(owner)
    assert not owner_gone(f"{socket.gethostname()}:{os.getppid()}:w0:abcdef")  # alive
    assert not owner_gone(f"elsewhere:{dead.stdout.strip()}:w0:abcdef")  # not ours to judge
    mine = worker_name("w0")
    assert not owner_gone(mine, mine=[mine])
    assert owner_gone(mine, mine=[])  # this pid, but an earlier process (a restarted container)
    claim = q.claim_next(owner)
    assert claim is not None
    assert q.reap() == []  # the lease has ten minutes left
    assert q.reap(gone=owner_gone) == []  # gone, but no heartbeat missed yet
    clock.advance(2 * settings.heartbeat_seconds + 1)  # two heartbeats missed
    assert q.reap() == []  # the lease has eight minutes left
    assert q.reap(gone=owner_gone) == [job_id]


def test_a_resumed_run_gets_the_horizon_set_asides_and_retries_of_the_killed_one(
    store: Store, tmp_path: Path
) -> None:
    """The engine resumes from ``summary.horizon``, ``failures`` and ``retries`` as well as
    from the steps; they are replayed from the events stored with the steps."""
    settings = make_settings(tmp_path)
    q = JobQueue(store, settings)
    account, _, (job_id,) = queued_jobs(store, settings)
    claim = q.claim_next("w")
    assert claim is not None
    aside = {"element": "r0c1", "bound": "seq", "reason": "P_seq: no solution within t_max"}
    q.record(
        claim,
        [
            {"type": "subgoal_solved", "subgoal": 0, "n_h": 2, "seconds": 1.5, "steps": []},
            {"type": "subgoal_failed", "subgoal": 1, "n_h": 1, "seconds": 2.0, "reason": "x"},
            {"type": "set_aside", "failures": [aside]},
            {"type": "retry", "elements": ["r0c1"]},
            {"type": "subgoal_failed", "subgoal": 1, "n_h": 1, "seconds": 0.5, "reason": "x"},
            {"type": "set_aside", "failures": [aside]},
        ],
        [step(0, 0, "r0c0")],
    )
    q.release(claim, "the planning process ended with signal SIGKILL")
    again = q.claim_next("w")
    assert again is not None
    plan = resume_plan(q.job_input(again))
    assert plan is not None and [s.element for s in plan.steps] == ["r0c0"]
    assert plan.summary.horizon == [2] and plan.summary.subgoals == 1
    assert [f.element for f in plan.summary.failures] == ["r0c1"]
    assert plan.summary.retries == {"r0c1": 1}
    assert plan.summary.planning_seconds == 4.0
    q.finish(again, "cancelled")
    header = PlanService(store).document(account, job_id)
    assert '"retries":{"r0c1":1}' in header and '"horizon":[2]' in header


def test_a_retry_brings_back_what_rested_on_the_retried_element() -> None:
    failures = [
        {"element": "a", "bound": "pose", "reason": "out of reach"},
        {"element": "b", "bound": "stab", "reason": "it rests only on a"},
        {"element": "c", "bound": "seq", "reason": "no solution"},
    ]
    events: list[dict[str, Any]] = [
        {"type": "set_aside", "failures": failures},
        {"type": "retry", "elements": ["a"]},
    ]
    state = replay(events, placed=set(), subgoals=[])
    assert [f["element"] for f in state["failures"]] == ["c"] and state["retries"] == {"a": 1}
    placed_later = replay(events[:1], placed={"a"}, subgoals=[0, 0, 1])
    assert [f["element"] for f in placed_later["failures"]] == ["b", "c"]
    assert placed_later["horizon"] == [1, 1]


def test_a_run_that_goes_back_deletes_the_steps_it_undid(store: Store, tmp_path: Path) -> None:
    """A ``backtrack`` event deletes the stored steps from ``keep`` on, in the same transaction
    as the steps solved after it; its elements come back from the set-aside list."""
    from backend.jobs.supervisor import Supervisor

    settings = make_settings(tmp_path)
    q = JobQueue(store, settings)
    queued_jobs(store, settings)
    claim = q.claim_next("w")
    assert claim is not None
    aside = {"element": "r0c1", "bound": "rrt", "reason": "no path"}
    first = [step(0, 0, "r0c0"), step(1, 1, "r1c0"), step(2, 2, "r1c1")]
    assert q.record(claim, [{"type": "set_aside", "failures": [aside]}], first).held
    # The next heartbeat: one more step, then the run goes back to step 1 and places r0c1.
    pending: list[Any] = []
    sup = Supervisor(q, settings)
    events = [
        sup._event({"type": "subgoal_solved", "steps": [step(3, 3, "r2c0").model_dump()]}, pending),
        sup._event({"type": "backtrack", "keep": 1, "undone": 3, "elements": ["r0c1"]}, pending),
        sup._event({"type": "subgoal_solved", "steps": [step(1, 1, "r0c1").model_dump()]}, pending),
    ]
    assert [st.element for st in pending] == ["r0c1"]
    assert q.record(claim, events, pending).held
    inp = q.job_input(claim)
    assert [json.loads(t)["element"] for t in inp.steps] == ["r0c0", "r0c1"]
    assert inp.run["failures"] == []
    assert [b["elements"] for b in inp.run["backtracks"]] == [["r0c1"]]
    plan = resume_plan(inp)
    assert plan is not None and plan.summary.backtracks[0].keep == 1
