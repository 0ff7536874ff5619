"""The scale-out path: the API with ``--executor celery`` on PostgreSQL, ``montage worker``
processes on Redis; jobs finish, a SIGKILLed child resumes, claims never collide on PostgreSQL.
The jobs run the real engine (``paths: false``) on stacks of stone blocks.

Needs the services of ``tests/backend/services.sh`` (marker ``services``): each test gets a
database of its own on that PostgreSQL server, and the broker's database is flushed.
"""

from __future__ import annotations

import os
import secrets
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from backend_helpers import (
    FAST,
    REPO,
    ServerProcess,
    check_real_steps,
    child_env,
    child_pids,
    free_port,
    read_events,
    stack_below,
    stack_zip,
    upload,
    wait_for,
    wait_job,
)

REDIS = os.environ.get("MONTAGE_TEST_REDIS_URL")
POSTGRES = os.environ.get("MONTAGE_TEST_POSTGRES_URL")

pytestmark = [
    pytest.mark.services,
    pytest.mark.slow,  # Celery workers, planning children, PostgreSQL: 3 to 9 s each
    pytest.mark.skipif(
        not (REDIS and POSTGRES),
        reason="needs MONTAGE_TEST_REDIS_URL and MONTAGE_TEST_POSTGRES_URL: "
        'eval "$(bash tests/backend/services.sh start)"',
    ),
]


@pytest.fixture
def pg_url() -> Iterator[str]:
    """A PostgreSQL database of this test's own."""
    import psycopg

    assert POSTGRES is not None
    name = f"montage_{secrets.token_hex(4)}"
    admin = POSTGRES.replace("postgresql+psycopg://", "postgresql://")
    with psycopg.connect(admin, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    yield POSTGRES.rsplit("/", 1)[0] + "/" + name
    with psycopg.connect(admin, autocommit=True) as conn:
        conn.execute(f'DROP DATABASE "{name}" WITH (FORCE)')


@pytest.fixture
def broker() -> str:
    """The test Redis, its database 5 emptied."""
    import redis

    assert REDIS is not None
    url = REDIS.rsplit("/", 1)[0] + "/5"
    redis.Redis.from_url(url).flushdb()
    return url


def _env() -> dict[str, str]:
    return child_env(
        MONTAGE_LEASE_SECONDS="3",
        MONTAGE_HEARTBEAT_SECONDS="0.5",
        MONTAGE_REAP_SECONDS="0.5",
    )


@pytest.fixture
def cluster(
    tmp_path: Path, pg_url: str, broker: str
) -> Iterator[tuple[ServerProcess, list[subprocess.Popen[bytes]]]]:
    """The API (celery executor) and two workers of concurrency 2."""
    common = ["--database-url", pg_url, "--broker-url", broker, "--log-level", "warning"]
    api = ServerProcess(
        tmp_path, free_port(), _env(), "--executor", "celery", "--no-preload", *common
    )
    api.start()
    workers = []
    for i in range(2):
        log = open(tmp_path / f"worker-{i}.log", "wb")  # noqa: SIM115
        workers.append(
            subprocess.Popen(
                [sys.executable, "-m", "backend.cli", "worker", "--concurrency", "2", *common],
                env=_env(),
                cwd=REPO,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,  # its pool processes are in its group: stopped together
            )
        )
    yield api, workers
    api.stop()
    for w in workers:
        os.killpg(w.pid, signal.SIGTERM)
    for w in workers:
        try:
            w.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(w.pid, signal.SIGKILL)
            w.wait(10)


def test_celery_workers_run_jobs_from_postgresql(
    cluster: tuple[ServerProcess, list[subprocess.Popen[bytes]]],
) -> None:
    api, _ = cluster
    with httpx.Client(base_url=api.url, timeout=60) as c:
        assert c.get("/api/health").json()["executor"] == "celery"
        design = upload(c, stack_zip(4)).json()
        params = {**FAST, "n_max": 2}
        jobs = [
            c.post("/api/jobs", json={"design_id": design["id"], "params": params}).json()
            for _ in range(3)
        ]
        for job in jobs:
            done = wait_job(c, job["id"], timeout=240)
            assert done["status"] == "succeeded", api.log()
            plan = c.get(f"/api/jobs/{job['id']}/plan").json()
            assert plan["status"] == "complete" and plan["parameters"]["n_max"] == 2
            check_real_steps(plan["steps"], {f"s{i}" for i in range(4)}, stack_below(4))
            events = read_events(c, job["id"])
            assert events[-1][1] == "job_finished" and "celery" in events[1][2]["worker"]


def test_a_sigkilled_child_under_celery_resumes(
    cluster: tuple[ServerProcess, list[subprocess.Popen[bytes]]],
) -> None:
    api, _ = cluster
    with httpx.Client(base_url=api.url, timeout=60) as c:
        design = upload(c, stack_zip(6)).json()
        job = c.post("/api/jobs", json={"design_id": design["id"], "params": FAST}).json()
        wait_for(
            lambda: c.get(f"/api/jobs/{job['id']}").json()["progress"]["placed"] >= 2, timeout=240
        )
        (pid,) = wait_for(lambda: child_pids(job["id"]))
        os.kill(pid, signal.SIGKILL)
        done = wait_job(c, job["id"], timeout=240)
        assert done["status"] == "succeeded" and done["attempts"] == 2
        plan = c.get(f"/api/jobs/{job['id']}/plan").json()
        check_real_steps(plan["steps"], {f"s{i}" for i in range(6)}, stack_below(6))


def test_four_processes_claim_each_job_once_on_postgresql(pg_url: str, tmp_path: Path) -> None:
    from backend_helpers import claim_in_processes, make_settings, queued_jobs

    from backend.store import Store
    from backend.store.migrate import check

    store = Store(pg_url)
    try:
        store.migrate()
        check(store)  # the migrations match the models on PostgreSQL too
        settings = make_settings(tmp_path, database_url=pg_url, max_active_jobs=10_000)
        _, _, ids = queued_jobs(store, settings, jobs=300)
    finally:
        store.dispose()
    claimed = claim_in_processes(pg_url, timeout=120)
    assert sorted(claimed) == sorted(ids)
