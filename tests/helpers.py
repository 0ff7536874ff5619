"""Helpers shared by the tests: paths of the real designs, meshes, bundles."""

from __future__ import annotations

import zipfile
from collections.abc import Sequence
from pathlib import Path

import trimesh

REPO = Path(__file__).resolve().parents[1]
SHARED_DESIGNS = REPO.parent / "shared" / "designs"


def obj_bytes(mesh: trimesh.Trimesh) -> bytes:
    """A mesh as OBJ text."""
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in mesh.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    return ("\n".join(lines) + "\n").encode()


def box(size: Sequence[float], center: Sequence[float] = (0, 0, 0)) -> trimesh.Trimesh:
    """A box mesh of ``size`` centred at ``center`` (world coordinates)."""
    m = trimesh.creation.box(extents=size)
    m.apply_translation(center)
    return m


def zip_folder(folder: Path, out: Path) -> Path:
    """Zip a bundle folder (paths relative to it)."""
    with zipfile.ZipFile(out, "w") as zf:
        for p in sorted(folder.rglob("*")):
            if p.is_file():
                zf.write(p, p.relative_to(folder).as_posix())
    return out
