"""Deterministic ``montage.design/1`` bundles: the same design gives the same bytes.

A bundle is a ZIP with ``design.json`` and one ``meshes/<id>.obj`` per element. Everything
that could vary between runs is fixed: entry order (sorted), timestamps (1980-01-01),
permissions (0644), compression (deflate, level 9), JSON key order and number formatting
(rounded to 1e-6 m), and the OBJ text (written here, six decimals, no exporter headers).
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray

from planner.formats.schema import DesignSpec

#: Coordinates are written to 1e-6 m: far below any fabrication tolerance, and short.
DECIMALS = 6
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
_ZIP_MODE = 0o100644 << 16


def _round_floats(value: Any) -> Any:
    if isinstance(value, bool) or value is None or isinstance(value, int | str):
        return value
    if isinstance(value, float | np.floating):
        x = float(value)
        if not math.isfinite(x):
            raise ValueError(f"non-finite number {x} in design.json")
        return round(x, DECIMALS) + 0.0  # + 0.0 turns -0.0 into 0.0
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, Mapping):
        return {str(k): _round_floats(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [_round_floats(v) for v in value]
    raise TypeError(f"cannot write {type(value).__name__} to design.json")


def design_json_bytes(spec: Mapping[str, Any] | DesignSpec) -> bytes:
    """``design.json`` text: validated, sorted keys, indent 1, numbers rounded to 1e-6."""
    doc = (
        spec.model_dump(mode="json", exclude_none=True)
        if isinstance(spec, DesignSpec)
        else dict(spec)
    )
    doc = _round_floats(doc)
    DesignSpec.model_validate(doc)
    return (json.dumps(doc, sort_keys=True, indent=1, ensure_ascii=True) + "\n").encode()


def _num(x: float) -> str:
    return f"{round(x, DECIMALS) + 0.0:.{DECIMALS}f}"


def obj_text(vertices: NDArray[np.float64], faces: NDArray[np.int64], name: str) -> str:
    """OBJ text of a triangle mesh: ``v x y z`` with six decimals, ``f i j k`` (1-based)."""
    lines = [f"o {name}"]
    lines += [f"v {_num(x)} {_num(y)} {_num(z)}" for x, y, z in np.asarray(vertices, float)]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(faces, np.int64)]
    return "\n".join(lines) + "\n"


def mesh_path(element_id: str) -> str:
    """Path of an element's mesh inside the bundle."""
    return f"meshes/{element_id}.obj"


def bundle_bytes(
    spec: Mapping[str, Any] | DesignSpec, meshes: Mapping[str, trimesh.Trimesh]
) -> bytes:
    """The bundle ZIP as bytes (see :func:`write_bundle`)."""
    entries = {"design.json": design_json_bytes(spec)}
    for element_id, mesh in meshes.items():
        entries[mesh_path(element_id)] = obj_text(mesh.vertices, mesh.faces, element_id).encode()
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3
            info.external_attr = _ZIP_MODE
            archive.writestr(
                info, entries[name], compress_type=zipfile.ZIP_DEFLATED, compresslevel=9
            )
    return buffer.getvalue()


def write_bundle(
    path: str | Path,
    spec: Mapping[str, Any] | DesignSpec,
    meshes: Mapping[str, trimesh.Trimesh],
) -> None:
    """Write a deterministic bundle ZIP: ``design.json`` plus ``meshes/<id>.obj`` per mesh.

    Args:
        path: the ZIP file to write (its folder must exist).
        spec: the ``design.json`` document; validated against :class:`DesignSpec`.
        meshes: element id → mesh in world coordinates, written as ``meshes/<id>.obj``.
    """
    Path(path).write_bytes(bundle_bytes(spec, meshes))


def read_bundle(path: str | Path) -> tuple[dict[str, Any], dict[str, trimesh.Trimesh]]:
    """Read a bundle written by :func:`write_bundle`: the ``design.json`` dict and the meshes."""
    with zipfile.ZipFile(path) as archive:
        spec: dict[str, Any] = json.loads(archive.read("design.json"))
        meshes = {}
        for element in spec["elements"]:
            text = archive.read(element["mesh"]).decode()
            meshes[element["id"]] = parse_obj(text)
    return spec, meshes


def parse_obj(text: str) -> trimesh.Trimesh:
    """A triangle mesh from the OBJ text :func:`obj_text` writes (``v`` and ``f`` lines)."""
    vertices, faces = [], []
    for line in text.splitlines():
        if line.startswith("v "):
            vertices.append([float(t) for t in line.split()[1:4]])
        elif line.startswith("f "):
            faces.append([int(t.split("/")[0]) - 1 for t in line.split()[1:4]])
    return trimesh.Trimesh(np.array(vertices), np.array(faces, dtype=np.int64), process=False)
