"""Everything a running service holds: settings, store, services, executor, reaper."""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from pathlib import Path

from backend.jobs.executor import Executor, Reaper, make_executor
from backend.jobs.tempdirs import clean_stale
from backend.schemas.designs import DesignOptions
from backend.services.accounts import AccountService
from backend.services.designs import DesignService
from backend.services.jobs import JobService
from backend.services.plans import PlanService
from backend.services.queue import JobQueue
from backend.settings import Settings
from backend.store import Store

log = logging.getLogger(__name__)


@dataclass
class ServiceState:
    """The service's parts, built once per process by :func:`start_services`."""

    settings: Settings
    store: Store
    accounts: AccountService
    designs: DesignService
    jobs: JobService
    plans: PlanService
    executor: Executor
    reaper: Reaper
    local_account_id: int | None

    def close(self) -> None:
        """Stop the workers (their jobs go back to the queue) and close the store."""
        self.reaper.stop()
        self.executor.stop()
        self.store.dispose()


def preload(state: ServiceState, files: tuple[Path, ...]) -> None:
    """Store each design file for the local account unless it holds that upload already."""
    if state.local_account_id is None:
        return
    for path in files:
        if not path.is_file():
            log.warning("preload: %s does not exist; skipped", path)
            continue
        data = path.read_bytes()
        # A restart must not add the sample again.
        if state.designs.find_upload(state.local_account_id, path.name, data) is not None:
            continue
        try:
            design = state.designs.upload(
                state.local_account_id, data, path.name, DesignOptions(), name=path.stem
            )
        except Exception as exc:
            log.warning("preload: %s not loaded: %s", path, exc)
            continue
        log.info("preloaded %s as design %d", path.name, design.id)


def start_services(settings: Settings) -> ServiceState:
    """Migrate the store, create the local account, start the executor and the reaper."""
    clean_stale()
    store = Store(settings.url)
    store.migrate()
    accounts = AccountService(store)
    local = accounts.ensure(settings.local_account) if settings.auth == "local" else None
    queue = JobQueue(store, settings)
    executor = make_executor(queue, settings)
    state = ServiceState(
        settings=settings,
        store=store,
        accounts=accounts,
        designs=DesignService(store, settings),
        jobs=JobService(store, settings, executor.notify),
        plans=PlanService(store),
        executor=executor,
        reaper=Reaper(queue, settings, executor),
        local_account_id=local,
    )
    executor.start()
    state.reaper.start()
    if settings.preload:
        # Loading a large sample takes seconds: serve at once and store it meanwhile.
        threading.Thread(
            target=preload, args=(state, settings.preload), name="montage-preload", daemon=True
        ).start()
    return state
