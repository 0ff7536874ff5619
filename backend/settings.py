"""The service's one ``Settings`` class: the API, the store, the workers and the limits.

Values come from keyword arguments (the CLI), then ``MONTAGE_*`` environment variables, then
the defaults below. The defaults are those of ``montage serve`` on a laptop: one user, bound to
127.0.0.1, SQLite under ``./var``, embedded workers. :meth:`Settings.check_safe` refuses the
combinations that would expose that single-user mode to a network.
"""

from __future__ import annotations

import ipaddress
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

MiB = 1024 * 1024


class UnsafeSettingsError(ValueError):
    """A combination of settings that must not run (for instance no authentication on a LAN)."""


def is_loopback(host: str) -> bool:
    """True when ``host`` names this machine only (127.0.0.0/8, ::1, ``localhost``)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class Settings(BaseSettings):
    """Configuration of the Montage service."""

    model_config = SettingsConfigDict(env_prefix="MONTAGE_", frozen=True, extra="forbid")

    # --- where and how it serves -------------------------------------------------------------
    host: str = Field(default="127.0.0.1", description="Address the API binds to.")
    port: int = Field(default=8000, ge=0, le=65535, description="TCP port (0: any free port).")
    auth: Literal["local", "token"] = Field(
        default="local",
        description="local: one implicit user, no credentials (loopback only); "
        "token: every request carries `Authorization: Bearer <token>`.",
    )
    local_account: str = Field(default="local", description="Account name of the local mode.")
    allowed_hosts: tuple[str, ...] = Field(
        default=(),
        description="Host names the local mode answers to besides the loopback names and the "
        "bound address (a browser at another name is refused: DNS rebinding).",
    )
    data_dir: Path = Field(default=Path("var"), description="Folder of the default SQLite file.")
    database_url: str | None = Field(
        default=None,
        description="SQLAlchemy URL; default sqlite:///<data_dir>/montage.sqlite. "
        "Use postgresql+psycopg://… when workers run on several machines.",
    )
    preload: tuple[Path, ...] = Field(
        default=(),
        description="Design files stored for the local account at start-up (skipped when the "
        "account already holds a design with the same content).",
    )

    # --- jobs --------------------------------------------------------------------------------
    executor: Literal["embedded", "celery", "none"] = Field(
        default="embedded",
        description="embedded: supervisor threads in the API process; celery: tasks on a "
        "Celery broker run by `montage worker`; none: only queue jobs (tests, API-only).",
    )
    workers: int = Field(default=1, ge=1, le=64, description="Embedded jobs running at once.")
    broker_url: str = Field(default="redis://127.0.0.1:6379/0", description="Celery broker.")
    engine: str = Field(
        default="planner.run:plan_design",
        description="`module:function` the job child calls to plan (the engine's entry point).",
    )
    nlp_cache: str | None = Field(
        default=None,
        description="Folder where a job compiles the NLPs (P_pose, P_seq, P_full) to machine "
        "code on first use and loads them afterwards (`compile_dir` of the engine); unset: "
        "CasADi's virtual machine, which is not slower on the measured machine.",
    )
    blas_threads: int | None = Field(
        default=None,
        ge=1,
        description="Threads of the BLAS under IPOPT's MUMPS in a job; unset: the engine's "
        "default (1), or OpenBLAS's own `OPENBLAS_NUM_THREADS` when that is set.",
    )
    openblas_num_threads: str | None = Field(
        default=None,
        validation_alias="OPENBLAS_NUM_THREADS",
        description="OpenBLAS's own variable (no `MONTAGE_` prefix; OpenBLAS reads its value), "
        "read only to leave it standing: a job whose `blas_threads` is unset then keeps it.",
    )
    lease_seconds: float = Field(
        default=60.0, gt=0, description="A running job whose heartbeat is older is requeued."
    )
    heartbeat_seconds: float = Field(
        default=5.0, gt=0, description="How often a supervisor renews its lease."
    )
    reap_seconds: float = Field(default=5.0, gt=0, description="How often the reaper looks.")
    poll_seconds: float = Field(
        default=1.0, gt=0, description="How often an idle worker looks for queued jobs."
    )
    max_attempts: int = Field(
        default=5, ge=1, description="Starts of a job (crashes, lost leases) before it fails."
    )
    cancel_grace_seconds: float = Field(
        default=3.0, ge=0, description="Time a child gets to stop on cancel before SIGKILL."
    )
    progress_seconds: float = Field(
        default=0.5, ge=0, description="`progress` events closer than this are coalesced."
    )
    sse_poll_seconds: float = Field(
        default=0.25, gt=0, description="How often an event stream looks for new events."
    )
    sse_max_seconds: float = Field(
        default=300.0,
        gt=0,
        description="An event stream closes after this long; the client reconnects with "
        "Last-Event-ID (proxies drop connections that never end).",
    )

    # --- limits ------------------------------------------------------------------------------
    max_upload_bytes: int = Field(default=256 * MiB, gt=0, description="Largest upload.")
    max_unpacked_bytes: int = Field(
        default=512 * MiB, gt=0, description="Largest total an uploaded archive may unpack to."
    )
    max_files: int = Field(default=20_000, gt=0, description="Most files in an uploaded archive.")
    max_elements: int = Field(default=5_000, gt=0, description="Most elements in a design.")
    max_active_jobs: int = Field(
        default=4, ge=1, description="Queued plus running jobs one account may have."
    )
    max_concurrent_validations: int = Field(
        default=2, ge=1, description="Uploads checked at once (each loads meshes, CPU-bound)."
    )

    @model_validator(mode="after")
    def _check_intervals(self) -> Settings:
        if self.heartbeat_seconds >= self.lease_seconds:
            raise ValueError("heartbeat_seconds must be shorter than lease_seconds")
        return self

    @property
    def job_blas_threads(self) -> int | None:
        """The BLAS threads a job's process sets (None: OpenBLAS keeps its own count)."""
        from planner.nlp.komo import blas_threads_for

        return blas_threads_for(self.blas_threads, self.openblas_num_threads is not None)

    @property
    def url(self) -> str:
        """The database URL, with the SQLite default filled in."""
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'montage.sqlite').as_posix()}"

    def check_safe(self) -> None:
        """Refuse to serve the single-user mode beyond loopback (raises UnsafeSettingsError)."""
        if self.auth == "local" and not is_loopback(self.host):
            raise UnsafeSettingsError(
                f"auth 'local' has no credentials and serves only 127.0.0.1; binding {self.host} "
                "needs --auth token (MONTAGE_AUTH=token)"
            )
