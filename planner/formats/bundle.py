"""Bundles: ``design.json`` + meshes (``montage.design/1``), and the ``elements.json`` layout.

The second layout is the one of the real designs in ``shared/designs/``: ``elements.json``
with ids, poses (``quaternion_wxyz``), ``is_support`` flags and a ``contacts`` list (typed
joints for timber), and ``meshes/<id>.obj`` in each element's frame.
"""

from __future__ import annotations

import json
import math
from typing import Any

from pydantic import ValidationError

from planner.errors import MeshError, SchemaError
from planner.formats.gltf import read_glb_meshes
from planner.formats.meshes import mesh_type_of, parse_mesh
from planner.formats.raw import ListedContact, RawDesign, RawElement
from planner.formats.schema import DesignSpec, JointSpec, StructureSpec
from planner.geometry import pose_to_matrix


def _loc(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def parse_design_json(data: bytes) -> DesignSpec:
    """Validate ``design.json``; a :class:`SchemaError` names the first bad field and element."""
    try:
        doc = json.loads(data)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SchemaError(
            f"design.json is not valid JSON ({exc})", field="design.json", code="json-invalid"
        ) from exc
    try:
        return DesignSpec.model_validate(doc)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = tuple(err["loc"])
        element = None
        if len(loc) >= 2 and loc[0] == "elements" and isinstance(loc[1], int):
            items = doc.get("elements") if isinstance(doc, dict) else None
            if isinstance(items, list) and loc[1] < len(items) and isinstance(items[loc[1]], dict):
                raw_id = items[loc[1]].get("id")
                element = str(raw_id) if raw_id is not None else None
        more = f" (and {exc.error_count() - 1} more)" if exc.error_count() > 1 else ""
        raise SchemaError(
            f"{err['msg']}{more}", element=element, field=_loc(loc) or "design.json"
        ) from exc


def _mesh(files: dict[str, bytes], path: str, element: str, field: str) -> tuple[Any, Any]:
    kind = mesh_type_of(path)
    if kind is None:
        raise MeshError(
            f"{path!r} is not a mesh type we read (OBJ, STL, PLY or GLB)",
            element=element,
            field=field,
            code="mesh-unsupported",
        )
    key = path.lstrip("./")
    if key not in files:
        raise MeshError(
            f"the mesh file {path!r} is not in the bundle",
            element=element,
            field=field,
            code="mesh-missing",
        )
    if kind == "glb":
        return read_glb_meshes(files[key], element=element, field=field)
    return parse_mesh(files[key], kind, element=element, field=field)


def from_design_json(files: dict[str, bytes], content_hash: str) -> RawDesign:
    """A bundle with ``design.json``."""
    spec = parse_design_json(files["design.json"])
    elements = []
    for n, e in enumerate(spec.elements):
        V, F = _mesh(files, e.mesh, e.id, f"elements[{n}].mesh")
        T = pose_to_matrix(e.pose.position, e.pose.quaternion_wxyz) if e.pose else None
        elements.append(
            RawElement(
                id=e.id,
                name=e.name or e.id,
                vertices=V,
                faces=F,
                T_file_element=T,
                field=f"elements[{n}]",
                mass=e.mass,
                density=e.density,
                material=e.material,
                support=e.support,
            )
        )
    return RawDesign(
        name=spec.name,
        elements=elements,
        source_format="bundle",
        units=spec.units,
        up_axis=spec.up_axis,
        material=spec.material,
        density=spec.density,
        structure=spec.structure,
        overlaps=spec.overlaps,
        site=spec.site,
        robots=spec.robots,
        joints=list(spec.joints),
        metadata=dict(spec.metadata),
        content_hash=content_hash,
        stated=frozenset(
            (spec.model_fields_set & {"material", "density", "up_axis"})
            | (spec.structure.model_fields_set & {"friction"})
        ),
        material_reason="design.json names no material",
    )


def from_elements_json(files: dict[str, bytes], content_hash: str) -> RawDesign:
    """A folder in the ``elements.json`` + ``meshes/<id>.obj`` layout."""
    try:
        doc = json.loads(files["elements.json"])
        items = doc["elements"]
        if not isinstance(items, list) or not items:
            raise TypeError("'elements' must be a non-empty list")
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as exc:
        raise SchemaError(
            f"elements.json is not readable ({exc})", field="elements.json", code="json-invalid"
        ) from exc
    units = doc.get("units", "m")
    up = str(doc.get("up_axis", "+Z")).lstrip("+").lower()
    if up not in ("y", "z"):
        raise SchemaError(f"up axis {up!r} is not y or z", field="elements.json.up_axis")
    elements = []
    for n, e in enumerate(items):
        where = f"elements[{n}]"
        try:
            eid = str(e["id"])
            mesh_path = str(e.get("mesh", f"meshes/{eid}.obj"))
            pose = e.get("pose")
            T = (
                pose_to_matrix(pose["position"], _quat(pose["quaternion_wxyz"], eid, where))
                if pose
                else None
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise SchemaError(
                f"the element entry is not readable ({exc})",
                element=str(e.get("id")) if isinstance(e, dict) else None,
                field=where,
            ) from exc
        V, F = _mesh(files, mesh_path, eid, f"{where}.mesh")
        elements.append(
            RawElement(
                id=eid,
                name=str(e.get("name") or eid),
                vertices=V,
                faces=F,
                T_file_element=T,
                field=where,
                mass=_positive(e, "mass", eid, where),
                density=_positive(e, "density", eid, where),
                material=_material(e.get("material"), f"{where}.material", eid),
                support=bool(e.get("is_support", e.get("support", False))),
            )
        )
    listed = _contact_list(doc)
    # Typed joints (timber) are declared joints: their overlaps are the joinery.
    joints = [
        JointSpec(a=c.a, b=c.b, type=c.joint_type) for c in listed or [] if c.joint_type is not None
    ]
    kind = str(doc.get("element_kind", ""))
    timber = "timber" in kind or "beam" in kind
    material = _material(doc.get("material"), "elements.json.material", None)
    structure = doc.get("structure") if isinstance(doc.get("structure"), dict) else {}
    friction = doc.get("friction", structure.get("friction"))
    joint_model = "connected" if timber else "dry"
    try:
        spec = StructureSpec(
            joint_model=structure.get("joint_model", joint_model),
            **({} if friction is None else {"friction": friction}),
        )
    except ValidationError as exc:
        err = exc.errors()[0]
        raise SchemaError(
            f"{err['msg']}", field=f"elements.json.{_loc(tuple(err['loc']))}", code="structure"
        ) from exc
    stated = {"up_axis"} if "up_axis" in doc else set()
    stated |= {"material"} if material else set()
    stated |= {"friction"} if friction is not None else set()
    density = _positive(doc, "density", None, "elements.json")
    stated |= {"density"} if density is not None else set()
    return RawDesign(
        name=str(doc.get("design", "design")),
        elements=elements,
        source_format="elements-json",
        units=units if units in ("m", "cm", "mm", "in", "ft") else "m",
        up_axis="y" if up == "y" else "z",
        material=material or ("timber" if timber else "stone"),
        density=density,
        structure=spec,
        joints=joints,
        metadata={k: doc[k] for k in ("source", "origin", "license") if k in doc},
        content_hash=content_hash,
        contact_list=listed,
        stated=frozenset(stated),
        material_reason=f"elements.json names no material; its element_kind {kind!r} reads as "
        + ("timber" if timber else "stone"),
    )


def _positive(e: Any, key: str, element: str | None, where: str) -> float | None:
    """An optional positive finite number of an elements.json entry."""
    value = e.get(key) if isinstance(e, dict) else None
    if value is None:
        return None
    try:
        out = float(value)
    except (TypeError, ValueError):
        out = math.nan
    if not (math.isfinite(out) and out > 0):
        raise SchemaError(
            f"{key} must be a positive number, not {value!r}",
            element=element,
            field=f"{where}.{key}",
            code="number-invalid",
        )
    return out


def _material(value: Any, where: str, element: str | None) -> str | None:
    if value is None:
        return None
    if not isinstance(value, str) or not value.strip():
        raise SchemaError(
            f"material must be a name such as 'stone', not {value!r}",
            element=element,
            field=where,
            code="material-invalid",
        )
    return value.strip().lower()


def _contact_list(doc: dict[str, Any]) -> list[ListedContact] | None:
    """elements.json ``contacts``: entries ``{"a", "b", ...}`` or ``{"elements": [a, b],
    "joint_type"}``; None when the file has no such list."""
    items = doc.get("contacts")
    if items is None:
        return None
    if not isinstance(items, list):
        raise SchemaError("'contacts' must be a list", field="elements.json.contacts")
    out = []
    for n, c in enumerate(items):
        where = f"contacts[{n}]"
        try:
            a, b = (c["a"], c["b"]) if "a" in c else c["elements"]
            kind = c.get("joint_type")
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise SchemaError(
                f"the contact entry is not readable ({exc}): it needs 'a' and 'b', or "
                "'elements': [a, b]",
                field=where,
                code="contact-unreadable",
            ) from exc
        out.append(ListedContact(str(a), str(b), where, None if kind is None else str(kind)))
    return out


def _quat(q: Any, element: str, where: str) -> list[float]:
    vals = [float(v) for v in q]
    if len(vals) != 4 or sum(v * v for v in vals) < 1e-18:
        raise SchemaError(
            "quaternion_wxyz is zero or not 4 numbers; a rotation needs a non-zero quaternion",
            element=element,
            field=f"{where}.pose.quaternion_wxyz",
            code="quaternion-zero",
        )
    return vals
