"""Reading uploaded files safely: ZIPs without path tricks, links or bombs, and folders."""

from __future__ import annotations

import hashlib
import io
import stat
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from planner import constants as K
from planner.errors import UnsafeArchiveError


@dataclass(frozen=True)
class Limits:
    """Caps on what one upload may unpack to."""

    max_unpacked_bytes: int = K.MAX_UNPACKED_BYTES
    max_files: int = K.MAX_ARCHIVE_FILES


def _safe_name(name: str) -> str:
    if "\\" in name or name.startswith("/") or (len(name) > 1 and name[1] == ":"):
        raise UnsafeArchiveError(
            "the archive holds an absolute path", field=name, code="zip-unsafe-path"
        )
    parts = PurePosixPath(name).parts
    if any(p == ".." for p in parts):
        raise UnsafeArchiveError(
            "the archive holds a path that leaves its folder ('..')",
            field=name,
            code="zip-unsafe-path",
        )
    return str(PurePosixPath(*[p for p in parts if p != "."]))


def read_zip(data: bytes, limits: Limits) -> dict[str, bytes]:
    """The files of a ZIP archive by normalised path; raises :class:`UnsafeArchiveError`.

    Sizes are enforced while reading, not taken from the headers, which a bomb can fake.
    """
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
        infos = zf.infolist()
    except (zipfile.BadZipFile, ValueError, EOFError, OSError) as exc:
        raise UnsafeArchiveError(f"the ZIP archive is damaged ({exc})", code="zip-damaged") from exc
    files = [i for i in infos if not i.is_dir()]
    if len(files) > limits.max_files:
        raise UnsafeArchiveError(
            f"the archive holds {len(files)} files, more than the limit of {limits.max_files}",
            code="zip-too-many-files",
        )
    out: dict[str, bytes] = {}
    total = 0
    for info in files:
        name = _safe_name(info.filename)
        mode = info.external_attr >> 16
        if stat.S_ISLNK(mode):
            raise UnsafeArchiveError(
                "the archive holds a symbolic link", field=info.filename, code="zip-link"
            )
        budget = limits.max_unpacked_bytes - total
        try:
            with zf.open(info) as fh:
                chunk = fh.read(budget + 1)
        except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError) as exc:
            raise UnsafeArchiveError(
                f"the file cannot be unpacked ({exc})", field=info.filename, code="zip-damaged"
            ) from exc
        total += len(chunk)
        if total > limits.max_unpacked_bytes:
            raise UnsafeArchiveError(
                f"the archive unpacks to more than {limits.max_unpacked_bytes // 2**20} MiB",
                field=info.filename,
                code="zip-too-large",
            )
        out[name] = chunk
    return _strip_common_folder(out)


def _strip_common_folder(files: dict[str, bytes]) -> dict[str, bytes]:
    """A ZIP of a folder holds ``folder/design.json``: drop the one leading folder."""
    tops = {PurePosixPath(n).parts[0] for n in files}
    if len(tops) == 1 and all(len(PurePosixPath(n).parts) > 1 for n in files):
        return {str(PurePosixPath(*PurePosixPath(n).parts[1:])): b for n, b in files.items()}
    return files


def read_folder(root: Path, limits: Limits) -> dict[str, bytes]:
    """The files under a folder by relative path, refusing links that leave it."""
    out: dict[str, bytes] = {}
    total = 0
    base = root.resolve()
    for path in sorted(root.rglob("*")):
        if path.is_dir():
            continue
        rel = path.relative_to(root).as_posix()
        if path.is_symlink() and not path.resolve().is_relative_to(base):
            raise UnsafeArchiveError(
                "the folder holds a link that leaves it", field=rel, code="zip-link"
            )
        data = path.read_bytes()
        total += len(data)
        if len(out) >= limits.max_files or total > limits.max_unpacked_bytes:
            raise UnsafeArchiveError(
                "the folder holds more than the upload limits allow",
                field=rel,
                code="zip-too-large",
            )
        out[rel] = data
    return out


def content_hash(files: dict[str, bytes]) -> str:
    """sha256 over the sorted paths and contents: the same bundle always hashes the same."""
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode())
        h.update(b"\0")
        h.update(hashlib.sha256(files[name]).digest())
    return h.hexdigest()
