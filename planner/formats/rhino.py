"""Rhino ``.3dm`` designs: every mesh object (or object carrying render meshes) is an element.

The element id is the object's name, or, for unnamed objects, its layer's full path with a
running number (``Layer::Sub#2``). Rhino is z-up; the file's model unit is converted. User
strings ``support``, ``mass``, ``density`` and ``material`` on an object are read.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import rhino3dm

from planner.errors import MeshError, SchemaError
from planner.formats.meshes import check_arrays
from planner.formats.raw import RawDesign, RawElement

_UNITS = {
    "Meters": "m",
    "Centimeters": "cm",
    "Millimeters": "mm",
    "Inches": "in",
    "Feet": "ft",
    "None": "m",
    "Unset": "m",
}


def _mesh_arrays(mesh: Any) -> tuple[np.ndarray, np.ndarray]:
    verts = mesh.Vertices
    V = np.array([[verts[i].X, verts[i].Y, verts[i].Z] for i in range(len(verts))], dtype=float)
    tris = []
    faces = mesh.Faces
    for i in range(faces.Count):
        a, b, c, d = faces[i]
        tris.append((a, b, c))
        if c != d:  # a quad
            tris.append((a, c, d))
    return V, np.array(tris, dtype=np.int64).reshape(-1, 3)


def _render_meshes(geom: Any) -> list[Any]:
    if isinstance(geom, rhino3dm.Mesh):
        return [geom]
    if isinstance(geom, rhino3dm.Extrusion):
        m = geom.GetMesh(rhino3dm.MeshType.Any)
        return [m] if m is not None else []
    if isinstance(geom, rhino3dm.Brep):
        out = []
        faces: Any = geom.Faces
        for i in range(len(faces)):
            m = faces[i].GetMesh(rhino3dm.MeshType.Any)
            if m is not None:
                out.append(m)
        return out
    return []


def _user(attrs: Any, key: str) -> str | None:
    value = attrs.GetUserString(key)
    return value if value else None


def from_3dm(data: bytes, content_hash: str) -> RawDesign:
    """A design from a Rhino file's mesh objects and render meshes."""
    # rhino3dm's type stubs miss the sequence protocols its tables have: treat them as Any.
    model: Any = rhino3dm.File3dm.FromByteArray(data)  # type: ignore[arg-type]
    if model is None:
        raise SchemaError("the 3DM file does not parse", field="design.3dm", code="3dm-damaged")
    layers = {model.Layers[i].Index: model.Layers[i].FullPath for i in range(len(model.Layers))}
    units = _UNITS.get(str(model.Settings.ModelUnitSystem).split(".")[-1])
    if units is None:
        raise SchemaError(
            f"the model unit {model.Settings.ModelUnitSystem} is not one we convert "
            "(m, cm, mm, in, ft)",
            field="Settings.ModelUnitSystem",
        )
    elements: list[RawElement] = []
    counters: dict[str, int] = {}
    skipped: list[str] = []
    for k in range(len(model.Objects)):
        obj = model.Objects[k]
        attrs = obj.Attributes
        layer = layers.get(attrs.LayerIndex, "Default")
        name = attrs.Name or ""
        if not name:
            counters[layer] = counters.get(layer, 0) + 1
            name = f"{layer}#{counters[layer]}"
        meshes = _render_meshes(obj.Geometry)
        where = f"object {name!r} (layer {layer!r})"
        if not meshes:
            if isinstance(obj.Geometry, rhino3dm.Brep | rhino3dm.Extrusion):
                raise MeshError(
                    "the object is a surface or solid without a render mesh; save the file "
                    "from Rhino with render meshes, or mesh it",
                    element=name,
                    field=where,
                    code="3dm-no-render-mesh",
                )
            skipped.append(name)
            continue
        parts = [_mesh_arrays(m) for m in meshes]
        V = np.concatenate([p[0] for p in parts]) if parts else np.zeros((0, 3))
        offsets = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
        F = np.concatenate([p[1] + o for p, o in zip(parts, offsets, strict=True)])
        V, F = check_arrays(V, F, element=name, field=where)
        mass = _user(attrs, "mass")
        density = _user(attrs, "density")
        try:
            elements.append(
                RawElement(
                    id=name,
                    name=name,
                    vertices=V,
                    faces=F,
                    T_file_element=None,
                    field=where,
                    mass=float(mass) if mass else None,
                    density=float(density) if density else None,
                    material=_user(attrs, "material"),
                    support=(_user(attrs, "support") or "").lower() in ("1", "true", "yes"),
                )
            )
        except ValueError as exc:
            raise SchemaError(
                f"a user string is not a number ({exc})", element=name, field=where
            ) from exc
    if not elements:
        raise MeshError("the 3DM file holds no mesh objects", field="design.3dm", code="mesh-empty")
    warnings = [f"{len(skipped)} objects without geometry we read were left out"] if skipped else []
    return RawDesign(
        name="design",
        elements=elements,
        source_format="3dm",
        units=units,  # type: ignore[arg-type]
        up_axis="z",
        warnings=warnings,
        stated=frozenset({"up_axis"}),  # Rhino's world is Z-up by definition
        material_reason="the 3DM file names no material (user string 'material')",
        content_hash=content_hash,
    )
