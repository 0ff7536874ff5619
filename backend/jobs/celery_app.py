"""The scale-out backend: Celery with Redis, the store on PostgreSQL.

A Celery task here is a wake-up, not a job: ``montage.run_next`` claims queued jobs from the
table (the same atomic claim as the embedded workers) and supervises them one after the other
until none is left. So a task delivered twice (acks_late redelivers a task that outlives
Redis's ``visibility_timeout``, or whose worker died) claims nothing twice, and a lost task
only delays a job until the next wake-up. Cancelling goes through the job row, never through
``revoke(terminate=True)``; the planning child is a ``subprocess``, which a Celery pool
process may start (a ``multiprocessing`` child it may not: pool processes are daemonic).
"""

from __future__ import annotations

import logging
import queue
import threading

from celery import Celery

from backend.jobs.executor import worker_name
from backend.jobs.supervisor import Supervisor
from backend.jobs.tempdirs import clean_stale
from backend.services.queue import JobQueue
from backend.settings import Settings
from backend.store import Store

log = logging.getLogger(__name__)

TASK = "montage.run_next"
QUEUE = "montage"

#: Seconds before Redis hands an unacknowledged task to another worker. A wake-up delivered
#: again is harmless (it claims whatever is queued, usually nothing), so the default suits.
VISIBILITY_TIMEOUT = 3600


def make_celery(settings: Settings) -> Celery:
    """The Celery app with the ``montage.run_next`` task bound to ``settings``."""
    app = Celery("montage", broker=settings.broker_url)
    app.conf.update(
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        task_default_queue=QUEUE,
        task_ignore_result=True,
        broker_connection_retry_on_startup=True,
        broker_transport_options={"visibility_timeout": VISIBILITY_TIMEOUT},
        worker_hijack_root_logger=False,
    )
    state: dict[str, JobQueue] = {}

    def job_queue() -> JobQueue:
        # Built in the pool process on first use: connections must not cross a fork.
        if "queue" not in state:
            clean_stale()
            state["queue"] = JobQueue(Store(settings.url), settings)
        return state["queue"]

    @app.task(name=TASK)
    def run_next() -> int:
        """Run queued jobs until none is left; returns how many this task ran."""
        q = job_queue()
        owner = worker_name("celery")
        supervisor = Supervisor(q, settings)
        ran = 0
        while (claim := q.claim_next(owner)) is not None:
            supervisor.run(claim)
            ran += 1
        return ran

    return app


class CeleryExecutor:
    """The API side: sends wake-ups to the broker from a thread (a slow broker never blocks a
    request); ``montage worker`` processes run the jobs."""

    def __init__(self, queue_: JobQueue, settings: Settings) -> None:
        self.queue = queue_
        self.app = make_celery(settings)
        self._wakeups: queue.Queue[int | None] = queue.Queue()
        self._thread = threading.Thread(target=self._send, name="montage-celery", daemon=True)

    def start(self) -> None:
        """Start the sender and wake one worker per job already waiting."""
        self._thread.start()
        for _ in range(min(self.queue.queued(), 1000)):
            self.notify()

    def notify(self) -> None:
        """Ask for one wake-up."""
        self._wakeups.put(1)

    def _send(self) -> None:
        while self._wakeups.get() is not None:
            try:
                self.app.send_task(TASK, queue=QUEUE)
            except Exception:
                # The reaper and the next job's wake-up will make up for a lost one.
                log.exception("could not send a wake-up to the broker")

    @property
    def owners(self) -> tuple[str, ...]:
        """None here: the workers are other processes."""
        return ()

    def stop(self, timeout: float = 10.0) -> None:
        """Stop the sender after what is pending."""
        self._wakeups.put(None)
        self._thread.join(timeout)


def run_worker(settings: Settings, concurrency: int, loglevel: str = "INFO") -> None:
    """``montage worker``: a Celery worker on the ``montage`` queue."""
    app = make_celery(settings)
    argv: list[str] = [
        "worker",
        f"--concurrency={concurrency}",
        f"--loglevel={loglevel}",
        f"--queues={QUEUE}",
        "--hostname=montage@%h",
        "--without-gossip",
        "--without-mingle",
    ]
    app.worker_main(argv)


__all__ = ["CeleryExecutor", "make_celery", "run_worker"]
