"""Jobs survive crashes: a SIGKILLed planning child, a SIGKILLed server, a restarted server.

Each job must finish with every step stored exactly once, and the run after the crash must
continue from the stored steps rather than plan them again. The jobs run the real engine
(``paths: false``) on a stack of sixteen stone blocks: a few tenths of a second per block
since P_seq got twice as fast (a stack of eight was done before the kill in a CI run), time
enough to kill the planning mid-job.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from backend_helpers import (
    FAST,
    LiveServer,
    ServerProcess,
    check_real_steps,
    child_env,
    child_pids,
    free_port,
    make_settings,
    read_events,
    stack_below,
    stack_zip,
    upload,
    wait_for,
    wait_job,
)

ELEMENTS = 16
NAMES = {f"s{i}" for i in range(ELEMENTS)}
#: Seconds to wait for a real job on a loaded machine (two child start-ups included).
TIMEOUT = 240

# Real jobs killed mid-run: 4 s with a child killed, 16 s with three starts of a server.
pytestmark = pytest.mark.slow


def _start_job(c: httpx.Client) -> tuple[dict[str, Any], dict[str, Any]]:
    design = upload(c, stack_zip(ELEMENTS)).json()
    job = c.post("/api/jobs", json={"design_id": design["id"], "params": FAST}).json()
    return design, job


def _placed(c: httpx.Client, job_id: int) -> int:
    placed: int = c.get(f"/api/jobs/{job_id}").json()["progress"]["placed"]
    return placed


def _check_exactly_once_and_resumed(
    c: httpx.Client, job_id: int, placed_before: int
) -> list[tuple[int, str, dict[str, Any]]]:
    plan = c.get(f"/api/jobs/{job_id}/plan").json()
    assert plan["status"] == "complete"
    check_real_steps(plan["steps"], NAMES, stack_below(ELEMENTS))
    summary = plan["summary"]
    assert summary["parts_placed"] == ELEMENTS and not summary["failures"]
    # The resumed run was given the killed run's horizon: one subgoal of n_h = 1 per block.
    assert summary["horizon"] == [1] * ELEMENTS and summary["subgoals"] == ELEMENTS
    assert sorted({s["subgoal"] for s in plan["steps"]}) == list(range(ELEMENTS))
    assert c.get(f"/api/jobs/{job_id}/plan/steps").json()["count"] == ELEMENTS
    events = read_events(c, job_id)
    starts = [i for i, e in enumerate(events) if e[1] == "job_started"]
    assert len(starts) >= 2
    resumed = [
        s["order"] for e in events[starts[-1] :] if e[1] == "subgoal_solved" for s in e[2]["steps"]
    ]
    # The last run planned only what had not been stored: it resumed, and its steps continue
    # the stored ones (each order once over all runs' reports).
    assert resumed and min(resumed) >= placed_before
    every = [s["order"] for e in events if e[1] == "subgoal_solved" for s in e[2]["steps"]]
    assert sorted(set(every)) == list(range(ELEMENTS))
    return events


@pytest.fixture
def server(tmp_path: Path) -> Iterator[LiveServer]:
    with LiveServer(make_settings(tmp_path, executor="embedded")) as srv:
        yield srv


def test_a_sigkilled_child_is_restarted_and_resumes(server: LiveServer) -> None:
    with server.client() as c:
        _, job = _start_job(c)
        wait_for(lambda: _placed(c, job["id"]) >= 3, timeout=TIMEOUT)
        (pid,) = wait_for(lambda: child_pids(job["id"]))
        os.kill(pid, signal.SIGKILL)
        before = _placed(c, job["id"])
        assert before < ELEMENTS, "the job ended before the kill"
        done = wait_job(c, job["id"], timeout=TIMEOUT)
        assert done["status"] == "succeeded" and done["attempts"] == 2
        events = _check_exactly_once_and_resumed(c, job["id"], before)
        (requeued,) = [e for e in events if e[1] == "job_requeued"]
        assert "signal SIGKILL" in requeued[2]["reason"]


def _process(tmp_path: Path) -> ServerProcess:
    env = child_env(
        MONTAGE_LEASE_SECONDS="2",
        MONTAGE_HEARTBEAT_SECONDS="0.4",
        MONTAGE_REAP_SECONDS="0.3",
        MONTAGE_POLL_SECONDS="0.2",
    )
    url = f"sqlite:///{tmp_path / 'montage.sqlite'}"
    return ServerProcess(
        tmp_path, free_port(), env, "--database-url", url, "--no-preload", "--log-level", "warning"
    )


def test_the_server_killed_or_stopped_mid_job_finishes_it_after_a_restart(tmp_path: Path) -> None:
    """First SIGKILL (a crash: the restarted server sees that the old worker process is gone
    and requeues the job, one more attempt), then SIGTERM (a clean stop: the job is given back
    at once, no attempt used)."""
    proc = _process(tmp_path).start()
    try:
        with httpx.Client(base_url=proc.url, timeout=30) as c:
            for sig, attempts, reason in (
                (signal.SIGKILL, 2, ("is gone", "expired")),  # whichever the reaper saw first
                (signal.SIGTERM, 1, ("stopped",)),
            ):
                _, job = _start_job(c)
                wait_for(lambda job=job: _placed(c, job["id"]) >= 3, timeout=TIMEOUT)
                wait_for(lambda job=job: child_pids(job["id"]))
                proc.kill(sig)
                # An orphaned child notices that its supervisor is gone and exits.
                wait_for(lambda job=job: not child_pids(job["id"]), timeout=10)
                proc.start()
                placed_before = _placed(c, job["id"])
                assert 3 <= placed_before < ELEMENTS
                done = wait_job(c, job["id"], timeout=TIMEOUT)
                assert done["status"] == "succeeded", proc.log()
                assert done["attempts"] == attempts, sig
                events = _check_exactly_once_and_resumed(c, job["id"], placed_before)
                reasons = [e[2]["reason"] for e in events if e[1] == "job_requeued"]
                assert len(reasons) == 1 and any(r in reasons[0] for r in reason), (sig, reasons)
    finally:
        proc.stop()
