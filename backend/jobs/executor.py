"""One executor interface, three backends: embedded threads, Celery tasks, or none.

Every backend runs the same :class:`~backend.jobs.supervisor.Supervisor` on jobs claimed from
the same table; they differ only in who wakes a worker when a job is queued. A reaper thread
beside the API requeues jobs whose lease expired (their worker died) and wakes a worker.
"""

from __future__ import annotations

import logging
import os
import secrets
import socket
import threading
from collections.abc import Collection
from typing import Protocol

from backend.jobs.supervisor import Supervisor
from backend.services.queue import JobQueue
from backend.settings import Settings

log = logging.getLogger(__name__)


def worker_name(slot: str) -> str:
    """A lease owner unique to this process start: host, pid, slot and a random tag."""
    return f"{socket.gethostname()}:{os.getpid()}:{slot}:{secrets.token_hex(3)}"


def owner_gone(owner: str, mine: Collection[str] = ()) -> bool:
    """True when a lease owner named a process of this host that no longer runs.

    ``mine`` are this process's own owners: another owner with this process's pid was an
    earlier process (a container restarted with the same pid). An owner of another host, or
    whose pid is alive (perhaps reused), is not judged: its lease will tell.
    """
    host, _, rest = owner.partition(":")
    pid_text = rest.split(":", 1)[0]
    if host != socket.gethostname() or not pid_text.isdigit():
        return False
    pid = int(pid_text)
    if pid == os.getpid():
        return owner not in mine
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


class Executor(Protocol):
    """Runs queued jobs somewhere."""

    def start(self) -> None:
        """Begin taking jobs."""

    def notify(self) -> None:
        """A job was queued (or requeued): wake a worker."""

    def stop(self, timeout: float = 10.0) -> None:
        """Stop taking jobs; running jobs go back to the queue."""

    @property
    def owners(self) -> Collection[str]:
        """The lease owners of this process's workers."""
        ...


class NoExecutor:
    """Queues jobs and runs none (an API-only process, or tests of the queue)."""

    def start(self) -> None:
        """Nothing to start."""

    def notify(self) -> None:
        """Nobody to wake."""

    def stop(self, timeout: float = 10.0) -> None:
        """Nothing to stop."""

    @property
    def owners(self) -> Collection[str]:
        """None."""
        return ()


class EmbeddedExecutor:
    """``settings.workers`` supervisor threads in this process, each running one child at a time."""

    def __init__(self, queue: JobQueue, settings: Settings) -> None:
        self.queue = queue
        self.settings = settings
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._owners = [worker_name(f"w{i}") for i in range(settings.workers)]

    @property
    def owners(self) -> Collection[str]:
        """The lease owners of the supervisor threads."""
        return tuple(self._owners)

    def start(self) -> None:
        """Start the supervisor threads."""
        for i in range(self.settings.workers):
            t = threading.Thread(target=self._loop, args=(i,), name=f"montage-worker-{i}")
            t.daemon = True
            t.start()
            self._threads.append(t)
        log.info("embedded executor: %d worker(s)", self.settings.workers)

    def notify(self) -> None:
        """Wake idle workers."""
        self._wake.set()

    def _loop(self, slot: int) -> None:
        owner = self._owners[slot]
        supervisor = Supervisor(self.queue, self.settings, stop=self._stop)
        while not self._stop.is_set():
            try:
                claim = self.queue.claim_next(owner)
            except Exception:
                log.exception("claiming a job failed")
                claim = None
            if claim is None:
                self._wake.wait(self.settings.poll_seconds)
                self._wake.clear()
                continue
            try:
                supervisor.run(claim)
            except Exception:
                log.exception("job %d: the supervisor failed", claim.job_id)
                try:
                    self.queue.release(claim, "the supervisor failed")
                except Exception:
                    log.exception("job %d: could not release; the reaper will", claim.job_id)

    def stop(self, timeout: float = 10.0) -> None:
        """Stop: kill running children and give their jobs back."""
        self._stop.set()
        self._wake.set()
        for t in self._threads:
            t.join(timeout)


class Reaper:
    """Requeues jobs of dead workers every ``reap_seconds`` and wakes the executor."""

    def __init__(self, queue: JobQueue, settings: Settings, executor: Executor) -> None:
        self.queue = queue
        self.settings = settings
        self.executor = executor
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="montage-reaper", daemon=True)

    def start(self) -> None:
        """Start the thread."""
        self._thread.start()

    def _loop(self) -> None:
        while not self._stop.wait(self.settings.reap_seconds):
            try:
                for _ in self.queue.reap(gone=self._gone):
                    self.executor.notify()
            except Exception:
                log.exception("reaper failed")

    def _gone(self, owner: str) -> bool:
        return owner_gone(owner, self.executor.owners)

    def stop(self) -> None:
        """Stop the thread."""
        self._stop.set()
        self._thread.join(5)


def make_executor(queue: JobQueue, settings: Settings) -> Executor:
    """The executor ``settings.executor`` names."""
    if settings.executor == "embedded":
        return EmbeddedExecutor(queue, settings)
    if settings.executor == "celery":
        from backend.jobs.celery_app import CeleryExecutor

        return CeleryExecutor(queue, settings)
    return NoExecutor()
