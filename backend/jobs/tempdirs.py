"""The temporary folder of a running job, and the cleaning of those a killed server left.

A job's child reads its copy of the design and writes its plan in ``montage-job<id>-*`` under
the system's temporary folder. ``TemporaryDirectory`` removes it when the job ends, but not
when the server is killed: then the copies stay. Each folder holds a lock file that its
supervisor keeps locked (``flock``) while the job runs, so that on start a server removes the
folders whose lock nobody holds, and never one of a job that still runs in another process on
this machine. A folder without a lock file (written before this) is removed once it is older
than :data:`UNLOCKED_AGE`, which also spares one that is being set up at this moment.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

log = logging.getLogger(__name__)

PREFIX = "montage-job"
LOCK = ".owner.lock"
#: Seconds after which a job folder without a lock file counts as left behind.
UNLOCKED_AGE = 3600.0


@contextlib.contextmanager
def job_folder(job_id: int, root: Path | None = None) -> Iterator[Path]:
    """A temporary folder for job ``job_id``, locked while the block runs, then removed."""
    with tempfile.TemporaryDirectory(prefix=f"{PREFIX}{job_id}-", dir=root) as tmp:
        fd = os.open(Path(tmp) / LOCK, os.O_CREAT | os.O_RDWR, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            yield Path(tmp)
        finally:
            os.close(fd)


def _abandoned(folder: Path, now: float) -> bool:
    lock = folder / LOCK
    if not lock.exists():
        return now - folder.stat().st_mtime > UNLOCKED_AGE
    try:
        fd = os.open(lock, os.O_RDWR)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False  # its job still runs
    finally:
        os.close(fd)
    return True


def clean_stale(root: Path | None = None) -> list[Path]:
    """Remove the job folders of this user that no running job holds; returns them."""
    removed = []
    now = time.time()
    for folder in Path(root or tempfile.gettempdir()).glob(PREFIX + "*"):
        try:
            if folder.is_symlink() or not folder.is_dir() or folder.stat().st_uid != os.getuid():
                continue
            if _abandoned(folder, now):
                shutil.rmtree(folder)
                removed.append(folder)
        except OSError as exc:
            log.warning("cannot clean %s: %s", folder, exc)
    if removed:
        log.info("removed %d temporary job folders left by a stopped server", len(removed))
    return removed


__all__ = ["LOCK", "PREFIX", "UNLOCKED_AGE", "clean_stale", "job_folder"]
