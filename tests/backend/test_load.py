"""A bounded load test on loopback: 50 concurrent uploads (the small samples and tiny stacks)
and 10 concurrent jobs of the real engine (``paths: false``) on the tiny ones, against
``montage serve`` in its own process. Nothing may be lost: every upload is stored with its
bytes, every job finishes with each step exactly once. The figures are printed (run with
``-s``) and written to ``load.json`` in the test's folder."""

from __future__ import annotations

import asyncio
import json
import statistics
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
from backend_helpers import (
    FAST,
    ServerProcess,
    check_real_steps,
    child_env,
    free_port,
    sample_files,
    stack_below,
    stack_zip,
    tower_zip,
)

UPLOADS = 50
JOBS = 10
#: Designs of at most this many elements get the jobs (the real engine plans them in seconds).
TINY = 5
#: The whole test must end within this, whatever the machine does.
BOUND_SECONDS = 280


async def _get(c: httpx.AsyncClient, url: str) -> httpx.Response:
    """A GET retried when the server closed an idle keep-alive connection just as the client
    reused it (a race every HTTP client meets under load; GET is safe to repeat)."""
    for attempt in range(3):
        try:
            return await c.get(url)
        except (httpx.ReadError, httpx.RemoteProtocolError):
            if attempt == 2:
                raise
            await asyncio.sleep(0.2)
    raise AssertionError("unreachable")


def _small_designs() -> list[tuple[str, bytes]]:
    """Uploads alternate between tiny designs (planned below) and the small samples."""
    tiny = [
        ("stack-3.zip", stack_zip(3)),
        ("tower-4.zip", tower_zip()),
        ("stack-5.zip", stack_zip(5)),
    ]
    small = [
        (p.name, p.read_bytes()) for p in sample_files() if p.name.startswith(("arch", "wall"))
    ]
    return [d for pair in zip(tiny, small, strict=False) for d in pair] + tiny[len(small) :]


def _quantiles(xs: list[float]) -> dict[str, float]:
    xs = sorted(xs)
    return {
        "p50": round(statistics.median(xs), 3),
        "p95": round(xs[int(0.95 * (len(xs) - 1))], 3),
        "max": round(xs[-1], 3),
    }


async def _run(url: str) -> dict[str, Any]:
    designs = _small_designs()
    limits = httpx.Limits(max_connections=UPLOADS + JOBS)
    async with httpx.AsyncClient(base_url=url, timeout=BOUND_SECONDS, limits=limits) as c:

        async def one_upload(i: int) -> tuple[float, dict[str, Any], bytes]:
            name, data = designs[i % len(designs)]
            t = time.monotonic()
            r = await c.post(
                "/api/designs", files={"file": (name, data)}, data={"name": f"load-{i}"}
            )
            assert r.status_code == 201, r.text
            return time.monotonic() - t, r.json(), data

        t0 = time.monotonic()
        uploads = await asyncio.gather(*(one_upload(i) for i in range(UPLOADS)))
        upload_wall = time.monotonic() - t0
        listed = (await c.get("/api/designs", params={"limit": 500})).json()
        missing = {u[1]["id"] for u in uploads} - {d["id"] for d in listed["data"]}
        altered = [
            design["id"]
            for _, design, data in uploads
            if (await c.get(f"/api/designs/{design['id']}/file")).content != data
        ]

        if missing or altered or listed["count"] != UPLOADS:
            return {
                "uploads_listed": listed["count"],
                "missing": sorted(missing),
                "altered": altered,
            }
        picked = [u[1] for u in uploads if u[1]["elements"] <= TINY][:JOBS]
        assert len(picked) == JOBS

        async def one_job(design: dict[str, Any]) -> tuple[float, dict[str, Any]]:
            t = time.monotonic()
            params = {**FAST, "n_max": 2}
            r = await c.post("/api/jobs", json={"design_id": design["id"], "params": params})
            assert r.status_code == 201, r.text
            job = r.json()
            while job["status"] not in ("succeeded", "failed", "cancelled"):
                await asyncio.sleep(0.2)
                job = (await _get(c, f"/api/jobs/{job['id']}")).json()
            assert job["status"] == "succeeded", job
            plan = (await _get(c, f"/api/jobs/{job['id']}/plan")).json()
            assert plan["status"] == "complete", plan["summary"]
            n = design["elements"]
            if n == 4:  # the tower
                check_real_steps(plan["steps"], set("abcd"), {"b": "a", "c": "b"})
            else:
                check_real_steps(plan["steps"], {f"s{i}" for i in range(n)}, stack_below(n))
            return time.monotonic() - t, job

        t0 = time.monotonic()
        jobs = await asyncio.gather(*(one_job(d) for d in picked))
        jobs_wall = time.monotonic() - t0
    return {
        "uploads": UPLOADS,
        "designs": [n for n, _ in designs],
        "upload_seconds": _quantiles([u[0] for u in uploads]),
        "uploads_wall_seconds": round(upload_wall, 3),
        "uploads_per_second": round(UPLOADS / upload_wall, 2),
        "jobs": JOBS,
        "job_seconds": _quantiles([j[0] for j in jobs]),
        "jobs_wall_seconds": round(jobs_wall, 3),
        "steps_stored": sum(j[1]["progress"]["placed"] for j in jobs),
        "uploads_listed": listed["count"],
        "missing": [],
        "altered": [],
    }


@pytest.mark.slow
def test_fifty_uploads_and_ten_jobs_at_once_lose_nothing(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'montage.sqlite'}"
    env = child_env(MONTAGE_MAX_ACTIVE_JOBS=str(JOBS))
    proc = ServerProcess(
        tmp_path,
        free_port(),
        env,
        "--database-url",
        url,
        "--no-preload",
        "--workers",
        "2",
        "--log-level",
        "warning",
    )
    proc.start()
    try:
        figures = asyncio.run(asyncio.wait_for(_run(proc.url), BOUND_SECONDS))
    finally:
        proc.stop()
    (tmp_path / "load.json").write_text(json.dumps(figures, indent=1))
    print("\nload figures:", json.dumps(figures, indent=1))
    # Every upload listed, and every stored original byte for byte what was sent.
    assert figures["uploads_listed"] == UPLOADS, figures
    assert figures["missing"] == [] and figures["altered"] == [], figures
