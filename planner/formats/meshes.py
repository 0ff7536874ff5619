"""Parsing one mesh file into checked vertex and face arrays."""

from __future__ import annotations

import io
import logging

import numpy as np
import trimesh

from planner.errors import MeshError

log = logging.getLogger(__name__)

#: Mesh file types an element may use, by file suffix.
MESH_TYPES = {"obj": "obj", "stl": "stl", "ply": "ply", "glb": "glb"}


def mesh_type_of(path: str) -> str | None:
    """The mesh type of a file name, or None when it is not a mesh we read."""
    suffix = path.rsplit(".", 1)[-1].lower() if "." in path else ""
    return MESH_TYPES.get(suffix)


def parse_mesh(
    data: bytes, file_type: str, *, element: str | None, field: str
) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) float64 and triangles (m, 3) int64 of a mesh file's bytes.

    Raises :class:`MeshError` naming ``element`` and ``field`` when the bytes do not parse,
    hold no triangles, or hold non-finite coordinates. trimesh returns an empty mesh instead
    of raising for garbage OBJ/STL, so emptiness is checked explicitly.
    """
    if not data.strip():
        raise MeshError("the mesh file is empty", element=element, field=field, code="mesh-empty")
    if file_type == "obj" and _obj_has_nonfinite(data):
        raise MeshError(
            "the mesh has NaN or infinite vertex coordinates",
            element=element,
            field=field,
            code="mesh-not-finite",
        )
    try:
        loaded = trimesh.load(
            io.BytesIO(data), file_type=file_type, force="mesh", process=False, skip_materials=True
        )
    except Exception as exc:  # trimesh raises many types for bad files
        raise MeshError(
            f"the {file_type.upper()} file does not parse ({type(exc).__name__}: {exc})",
            element=element,
            field=field,
            code="mesh-unparsable",
        ) from exc
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshError(
            f"the {file_type.upper()} file holds no triangle mesh",
            element=element,
            field=field,
            code="mesh-empty",
        )
    V = np.asarray(loaded.vertices, dtype=float)
    F = np.asarray(loaded.faces, dtype=np.int64)
    return check_arrays(V, F, element=element, field=field)


def check_arrays(
    V: np.ndarray, F: np.ndarray, *, element: str | None, field: str
) -> tuple[np.ndarray, np.ndarray]:
    """Validate vertex (n, 3) and face (m, 3) arrays; raises :class:`MeshError`."""
    V = np.asarray(V, dtype=float).reshape(-1, 3)
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    if len(F) == 0 or len(V) < 4:
        raise MeshError(
            f"the mesh has no solid ({len(V)} vertices, {len(F)} triangles)",
            element=element,
            field=field,
            code="mesh-empty",
        )
    if not np.all(np.isfinite(V)):
        raise MeshError(
            "the mesh has NaN or infinite vertex coordinates",
            element=element,
            field=field,
            code="mesh-not-finite",
        )
    if F.min() < 0 or F.max() >= len(V):
        raise MeshError(
            "the mesh refers to vertices it does not have",
            element=element,
            field=field,
            code="mesh-unparsable",
        )
    return V, F


def _obj_has_nonfinite(data: bytes) -> bool:
    """True when an OBJ's vertex lines hold nan or inf (trimesh would drop or keep them)."""
    for line in data.splitlines():
        if line[:2] == b"v ":
            low = line.lower()
            if b"nan" in low or b"inf" in low:
                return True
    return False
