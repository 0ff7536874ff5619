"""glTF 2.0 / GLB designs: one node per element, node name = id, node transform = target pose.

glTF files are in metres. The glTF specification says +Y is up, but the files that
architectural and planning tools write (Rhino through compas, trimesh) usually keep +Z; so
the up axis is what the file declares (``extras.up_axis`` on the asset or scene), else +Z with
a warning, and the caller can force either. Node ``extras``
may carry ``support``, ``mass``, ``density`` and ``material``.
"""

from __future__ import annotations

import io
import json
import struct
from typing import Any

import numpy as np
import trimesh

from planner.errors import MeshError, SchemaError
from planner.formats.meshes import check_arrays
from planner.formats.raw import RawDesign, RawElement

GLB_MAGIC = b"glTF"


def glb_json(data: bytes) -> dict[str, Any]:
    """The JSON chunk of a GLB file (or the document of a .gltf)."""
    try:
        if data[:4] == GLB_MAGIC:
            length = struct.unpack_from("<I", data, 12)[0]
            doc = json.loads(data[20 : 20 + length])
        else:
            doc = json.loads(data)
    except (struct.error, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise MeshError(
            f"the glTF file is damaged ({exc})", field="design.glb", code="gltf-damaged"
        ) from exc
    if not isinstance(doc, dict):
        raise MeshError("the glTF file holds no document", field="design.glb", code="gltf-damaged")
    return doc


def _scene(data: bytes, *, element: str | None, field: str) -> trimesh.Scene:
    try:
        scene = trimesh.load(io.BytesIO(data), file_type="glb", process=False)
    except Exception as exc:  # trimesh raises many types for bad files
        raise MeshError(
            f"the GLB file does not parse ({type(exc).__name__}: {exc})",
            element=element,
            field=field,
            code="mesh-unparsable",
        ) from exc
    if isinstance(scene, trimesh.Trimesh):
        scene = trimesh.Scene(scene)
    if not isinstance(scene, trimesh.Scene):
        raise MeshError("the GLB file holds no meshes", element=element, field=field)
    return scene


def read_glb_meshes(data: bytes, *, element: str, field: str) -> tuple[np.ndarray, np.ndarray]:
    """All meshes of a GLB file used as one element's mesh, in the file's root frame."""
    mesh = _scene(data, element=element, field=field).to_mesh()
    return check_arrays(mesh.vertices, mesh.faces, element=element, field=field)


def _extras(doc: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for part in (doc.get("asset", {}), *doc.get("scenes", [])):
        if isinstance(part, dict) and isinstance(part.get("extras"), dict):
            out.update(part["extras"])
    return out


def from_gltf(data: bytes, content_hash: str, up_axis: str = "auto") -> RawDesign:
    """A design from a GLB (or self-contained .gltf) whose nodes are the elements."""
    doc = glb_json(data)
    names = [n.get("name") for n in doc.get("nodes", []) if "mesh" in n]
    seen: set[str] = set()
    for k, name in enumerate(names):
        if not name:
            raise SchemaError(
                "a mesh node has no name; the node name is the element id",
                field=f"nodes[{k}].name",
                code="node-unnamed",
            )
        if name in seen:
            raise SchemaError(
                f"the id {name!r} is used by two nodes; ids must be unique",
                element=name,
                field=f"nodes[{k}].name",
                code="duplicate-id",
            )
        seen.add(name)
    node_extras = {
        n["name"]: n.get("extras", {})
        for n in doc.get("nodes", [])
        if n.get("name") and isinstance(n.get("extras", {}), dict)
    }
    scene = _scene(data, element=None, field="design.glb")
    elements: list[RawElement] = []
    world_v, world_f = [], []
    for node in scene.graph.nodes_geometry:
        T, geom = scene.graph[node]
        mesh = scene.geometry[geom]
        if not isinstance(mesh, trimesh.Trimesh):
            continue
        V, F = check_arrays(mesh.vertices, mesh.faces, element=node, field=f"node {node!r}")
        T = np.asarray(T, dtype=float)
        R = T[:3, :3]
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            # Scaled or mirrored node: bake the linear part into the mesh.
            V = V @ R.T
            translation = T[:3, 3].copy()
            T = np.eye(4)
            T[:3, 3] = translation
        ex = node_extras.get(node, {})
        elements.append(
            RawElement(
                id=str(node),
                name=str(ex.get("name", node)),
                vertices=V,
                faces=F,
                T_file_element=T,
                field=f"node {node!r}",
                mass=ex.get("mass"),
                density=ex.get("density"),
                material=ex.get("material"),
                support=bool(ex.get("support", False)),
            )
        )
        world_v.append(V @ T[:3, :3].T + T[:3, 3])
        world_f.append(F)
    if not elements:
        raise MeshError("the glTF file holds no mesh nodes", field="design.glb", code="mesh-empty")
    extras = _extras(doc)
    warnings = []
    up = str(extras.get("up_axis", up_axis)).lstrip("+").lower()
    if up not in ("y", "z"):
        up = "z"
        warnings.append(
            "up axis not declared in the file: taken as +Z, as the CAD and planning tools of "
            "our field write it (glTF's own convention is +Y: pass up_axis 'y' for such files)"
        )
    return RawDesign(
        name=str(extras.get("name", "design")),
        elements=elements,
        source_format="gltf",
        units="m",
        up_axis="y" if up == "y" else "z",
        material=str(extras.get("material", "timber")),
        overlaps=str(extras.get("overlaps", "error")),
        stated=frozenset(k for k in ("material", "up_axis") if k in extras),
        material_reason="the glTF file names no material (extras.material)",
        metadata={"generator": doc.get("asset", {}).get("generator", "")},
        warnings=warnings,
        content_hash=content_hash,
    )
