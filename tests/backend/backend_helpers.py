"""Helpers of the backend tests: live servers on loopback, design bundles, SSE reading."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
from collections.abc import Callable, Iterator
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

import httpx
from helpers import REPO, SHARED_DESIGNS, LiveUvicorn, box, bundle, zip_bytes
from helpers import wait_for as wait_for

from backend.api import create_app
from backend.api.state import ServiceState
from backend.client import iter_sse
from backend.schemas.designs import DesignOptions
from backend.schemas.jobs import JobCreate
from backend.services.accounts import AccountService
from backend.services.designs import DesignService
from backend.services.jobs import JobService
from backend.settings import Settings
from backend.store import Store
from planner.plan import PlanStep

HERE = Path(__file__).resolve().parent
#: The planning engine the service runs (its default setting, named here so tests say so).
ENGINE = "planner.run:plan_design"
#: The failure-injection engine of :mod:`failing_engine` (the real one, made to raise).
FAILING_ENGINE = "failing_engine:plan_design"
#: Planner parameters of the job tests: P_stab, P_pose and P_seq, no motion paths (fast).
FAST: dict[str, Any] = {"paths": False}
SAMPLES = REPO / "samples"


def make_settings(tmp_path: Path, **over: Any) -> Settings:
    """Settings for a test: its own SQLite file, short leases, the real engine, no preload."""
    values: dict[str, Any] = {
        "database_url": f"sqlite:///{tmp_path / 'montage.sqlite'}",
        "data_dir": tmp_path,
        "engine": ENGINE,
        "lease_seconds": 3.0,
        "heartbeat_seconds": 0.5,
        "reap_seconds": 0.5,
        "poll_seconds": 0.2,
        "cancel_grace_seconds": 1.0,
        "sse_poll_seconds": 0.05,
        "preload": (),
        **over,
    }
    return Settings(**values)


def child_env(**extra: str) -> dict[str, str]:
    """The environment of a server process: this checkout (and the failure-injection engine)
    importable by it and by its planning children."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(HERE), str(REPO), env.get("PYTHONPATH")) if p
    )
    env.update(extra)
    return env


class LiveServer(LiveUvicorn):
    """The app on a real uvicorn in a thread of the test process, on a free loopback port."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        super().__init__(create_app(settings))

    @property
    def state(self) -> ServiceState:
        """The running service's parts."""
        state: ServiceState = self.app.state.montage
        return state


class Clock:
    """The job table's clock, driven by the test: :func:`backend.store.models.utcnow`, which
    the queue reads for leases and heartbeats, runs ``advance``-d seconds ahead of the real
    one. A lease expires because the test says the time has passed, not because it slept."""

    def __init__(self, real: Callable[[], datetime]) -> None:
        self.real = real
        self.offset = timedelta()

    def now(self) -> datetime:
        """The real time plus what the test has advanced."""
        return self.real() + self.offset

    def advance(self, seconds: float) -> None:
        """Move the clock ``seconds`` forward."""
        self.offset += timedelta(seconds=seconds)


def free_port() -> int:
    """A TCP port free on loopback right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


class ServerProcess:
    """``python -m backend.cli serve`` as a separate process (to kill and restart it)."""

    def __init__(self, tmp_path: Path, port: int, env: dict[str, str], *args: str) -> None:
        self.tmp_path, self.port, self.env, self.args = tmp_path, port, env, args
        self.url = f"http://127.0.0.1:{port}"
        self.proc: subprocess.Popen[bytes] | None = None
        self.starts = 0

    def start(self, timeout: float = 60) -> ServerProcess:
        """Start it and wait until /api/health answers."""
        self.starts += 1
        log = open(self.tmp_path / f"server-{self.starts}.log", "wb")  # noqa: SIM115
        cmd = [sys.executable, "-m", "backend.cli", "serve", "--port", str(self.port), *self.args]
        self.proc = subprocess.Popen(
            cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT, cwd=REPO
        )
        proc = self.proc

        def healthy() -> bool:
            if proc.poll() is not None:
                raise RuntimeError(f"server exited: {self.log()}")
            try:
                return httpx.get(self.url + "/api/health", timeout=1).status_code == 200
            except httpx.TransportError:
                return False

        try:
            wait_for(healthy, timeout=timeout, interval=0.1)
        except TimeoutError:
            raise RuntimeError(f"server did not answer: {self.log()}") from None
        return self

    def log(self) -> str:
        """The last server log's tail."""
        path = self.tmp_path / f"server-{self.starts}.log"
        return path.read_text(errors="replace")[-4000:] if path.exists() else ""

    def kill(self, sig: int = signal.SIGKILL, timeout: float = 20) -> None:
        """Send ``sig`` to the server process and wait for it."""
        assert self.proc is not None
        self.proc.send_signal(sig)
        self.proc.wait(timeout)

    def stop(self) -> None:
        """SIGTERM (a clean shutdown) if still running."""
        if self.proc is not None and self.proc.poll() is None:
            self.kill(signal.SIGTERM)


def child_pids(job_id: int) -> list[int]:
    """Pids of the planning child processes of ``job_id`` (found by their spec path)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"backend.jobs.child" in cmd and any(f"montage-job{job_id}-".encode() in c for c in cmd):
            pids.append(int(entry.name))
    return pids


# --- bundles -------------------------------------------------------------------------------


def zip_dir(folder: Path) -> bytes:
    """A folder zipped, paths relative to it."""
    return zip_bytes(
        {
            p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*"))
            if p.is_file()
        }
    )


def wall_meshes(columns: int = 3, rows: int = 2, names: list[str] | None = None) -> dict[str, Any]:
    """A small running-bond wall of 1 × 0.4 × 0.5 m blocks standing on z = 0."""
    meshes = {}
    k = 0
    for r in range(rows):
        for c in range(columns):
            x = c * 1.0 + (0.5 if r % 2 else 0.0)
            eid = names[k] if names and k < len(names) else f"r{r}c{c}"
            meshes[eid] = box((1.0, 0.4, 0.5), (x, 0.0, 0.25 + 0.5 * r))
            k += 1
    return meshes


def wall_zip(
    columns: int = 3, rows: int = 2, names: list[str] | None = None, name: str = "wall"
) -> bytes:
    """:func:`wall_meshes` as a bundle."""
    return bundle(wall_meshes(columns, rows, names), name=name)


#: The stone block of the generated stacks and towers, m (small enough for both robots).
BLOCK = (0.6, 0.4, 0.3)


def stack_meshes(height: int, x: float = 0.0, prefix: str = "s") -> dict[str, Any]:
    """``height`` stone blocks stacked on z = 0 at ``x``: ``{prefix}0`` at the bottom."""
    return {f"{prefix}{i}": box(BLOCK, (x, 0.0, BLOCK[2] * (i + 0.5))) for i in range(height)}


def stack_zip(height: int, names: list[str] | None = None, name: str = "stack") -> bytes:
    """A stack as a bundle (elements renamed bottom up by ``names`` when given)."""
    meshes = stack_meshes(height)
    if names:
        meshes = dict(zip(names, meshes.values(), strict=True))
    return bundle(meshes, name=name, material="stone", site={"ground_z": 0})


def tower_zip() -> bytes:
    """Three stacked blocks ``a``, ``b``, ``c`` and ``d`` on the ground beside them."""
    meshes = dict(zip("abc", stack_meshes(3).values(), strict=True))
    meshes["d"] = box(BLOCK, (1.5, 0.0, BLOCK[2] / 2))
    return bundle(meshes, name="tower", material="stone", site={"ground_z": 0})


#: Element -> the element it rests on, in :func:`tower_zip`.
TOWER_BELOW = {"b": "a", "c": "b"}


def stack_below(height: int, prefix: str = "s") -> dict[str, str]:
    """Element -> the element it rests on, in a :func:`stack_zip` of ``height``."""
    return {f"{prefix}{i}": f"{prefix}{i - 1}" for i in range(1, height)}


def check_real_steps(
    steps: list[dict[str, Any]], elements: set[str], below: dict[str, str]
) -> None:
    """What a real plan must hold: each element placed exactly once, in ``order`` 0, 1, …;
    never floating (each block after the one ``below`` it); both agents' motions present."""
    assert [st["order"] for st in steps] == list(range(len(steps)))
    placed = [st["element"] for st in steps]
    assert len(placed) == len(set(placed)) and set(placed) == elements, placed
    for upper, lower in below.items():
        assert placed.index(lower) < placed.index(upper), (upper, lower, placed)
    for st in steps:
        agents = {tr["agent"] for tr in st["trajectories"]}
        assert agents == {"crane", "mobile"}, (st["element"], agents)
        assert all(len(tr["t"]) == len(tr["q"]) >= 2 for tr in st["trajectories"])
        assert {a["action"] for a in st["actions"]} >= {"pick", "place"}
        assert [a["agent"] for a in st["actions"]].count("mobile") >= 1


def queued_jobs(
    store: Store, settings: Settings, jobs: int = 1
) -> tuple[int, JobService, list[int]]:
    """Account ``alice``, a small wall of hers and ``jobs`` queued jobs of it: (account, the
    job service, the job ids)."""
    account = AccountService(store).ensure("alice")
    design = DesignService(store, settings).upload(
        account, wall_zip(2, 1), "w.zip", DesignOptions()
    )
    service = JobService(store, settings, notify=lambda: None)
    ids = [service.create(account, JobCreate(design_id=design.id)).id for _ in range(jobs)]
    return account, service, ids


#: A process that claims jobs of the database ``argv[1]`` as worker ``argv[2]`` until none is
#: left, printing each job id.
_CLAIMER = (
    "import sys\n"
    "from backend.store import Store\n"
    "from backend.settings import Settings\n"
    "from backend.services.queue import JobQueue\n"
    "q = JobQueue(Store(sys.argv[1]), Settings(lease_seconds=60))\n"
    "while (c := q.claim_next(sys.argv[2])) is not None:\n"
    "    print(c.job_id, flush=True)\n"
)


def claim_in_processes(database_url: str, processes: int = 4, timeout: float = 60) -> list[int]:
    """The ids of the jobs that ``processes`` worker processes claim at once, all of them
    until the queue is empty (each process exits cleanly)."""
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _CLAIMER, database_url, f"p{i}"],
            stdout=subprocess.PIPE,
            text=True,
            cwd=REPO,
        )
        for i in range(processes)
    ]
    claimed = [int(line) for p in procs for line in p.communicate(timeout=timeout)[0].split()]
    assert all(p.returncode == 0 for p in procs)
    return claimed


def step(order: int, subgoal: int, element: str) -> PlanStep:
    """A bare step record, for tests of the store alone (no motions)."""
    return PlanStep(order=order, subgoal=subgoal, element=element)


def sample_files() -> list[Path]:
    """The committed sample bundles (none until the samples land)."""
    return sorted(SAMPLES.glob("*.zip")) if SAMPLES.is_dir() else []


def shared_designs() -> list[tuple[str, str, bytes, dict[str, str]]]:
    """(id, filename, bytes, form fields) of each real design, from both layouts."""
    out: list[tuple[str, str, bytes, dict[str, str]]] = []
    if not SHARED_DESIGNS.is_dir():
        return out
    extra = {"timber_reciprocal_144": {"supports": "b068,b082"}}
    glb_extra = {"timber_reciprocal_144": {"supports": "b068,b082", "overlaps": "joints"}}
    for folder in sorted(p for p in SHARED_DESIGNS.iterdir() if p.is_dir()):
        out.append(
            (
                f"{folder.name}/folder",
                folder.name + ".zip",
                zip_dir(folder),
                extra.get(folder.name, {}),
            )
        )
        glb = folder / "design.glb"
        if glb.exists():
            out.append(
                (
                    f"{folder.name}/glb",
                    "design.glb",
                    glb.read_bytes(),
                    glb_extra.get(folder.name, {}),
                )
            )
    return out


# --- requests ------------------------------------------------------------------------------


def upload(
    client: httpx.Client, data: bytes, filename: str = "design.zip", **form: str
) -> httpx.Response:
    """POST /api/designs."""
    return client.post("/api/designs", files={"file": (filename, data)}, data=form)


def read_events(
    client: httpx.Client,
    job_id: int,
    last_event_id: int | None = None,
    limit: int | None = None,
    timeout: float = 60,
) -> list[tuple[int, str, dict[str, Any]]]:
    """Events of a job's SSE stream (from ``last_event_id``), until the stream ends or ``limit``."""
    headers = {"Last-Event-ID": str(last_event_id)} if last_event_id is not None else {}
    out: list[tuple[int, str, dict[str, Any]]] = []
    with client.stream("GET", f"/api/jobs/{job_id}/events", headers=headers, timeout=timeout) as r:
        assert r.status_code == 200, r.read()
        assert r.headers["content-type"].startswith("text/event-stream")
        for ident, event, data in iter_sse(r.iter_lines()):
            out.append((int(ident or 0), event, json.loads(data)))
            if limit is not None and len(out) >= limit:
                break
    return out


def wait_job(
    client: httpx.Client,
    job_id: int,
    timeout: float = 60,
    until: tuple[str, ...] = ("succeeded", "failed", "cancelled"),
) -> dict[str, Any]:
    """Poll a job until its status is one of ``until``."""
    last: dict[str, Any] = {}

    def finished() -> dict[str, Any] | None:
        last.update(client.get(f"/api/jobs/{job_id}").json())
        return dict(last) if last["status"] in until else None

    try:
        job: dict[str, Any] = wait_for(finished, timeout=timeout, interval=0.1)
    except TimeoutError:
        raise TimeoutError(f"job {job_id} still {last.get('status')}: {last}") from None
    return job


def iter_lines(text: str) -> Iterator[str]:
    """Lines of a text."""
    yield from text.splitlines()
