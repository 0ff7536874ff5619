"""IFC (2x3 and 4) through ifcopenshell: what a crane lifts as one element.

Real exports are not one element per lifted part. A precast unit from Tekla is an
``IfcElementAssembly`` whose parts (beams, plates, embeds) form one rigid body: it becomes ONE
element, its parts' meshes merged. A wall from Revit may be an axis whose blocks are
``IfcBuildingElementPart``s: the parts are the elements, the wall is not. Openings and other
features, and elements without geometry, are skipped; what was merged and what was skipped,
and why, is said in the design's warnings (``montage validate`` prints them).

Geometry comes from ``ifcopenshell.geom`` in world coordinates and metres, whatever the
file's length unit. The id is the element's GlobalId, its name the IFC Name. The mass is the
weight the file records (a ``NetWeight`` / ``GrossWeight`` quantity, or a ``Mass`` property),
else the material's density (``MassDensity`` of the material's properties, else its name as a
known material). A property ``IsSupport`` (any property set) marks a support.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from planner import constants as K
from planner.errors import MeshError, SchemaError
from planner.formats.raw import RawDesign, RawElement
from planner.formats.schema import StructureSpec

IFC_MAGIC = b"ISO-10303-21"

#: Words in a material's name and the material they stand for (the density table's names).
MATERIAL_WORDS: tuple[tuple[str, str], ...] = (
    ("concrete", "concrete"),
    ("beton", "concrete"),
    ("steel", "steel"),
    ("stahl", "steel"),
    ("alumin", "aluminium"),
    ("brick", "brick"),
    ("clt", "clt"),
    ("timber", "timber"),
    ("wood", "timber"),
    ("glulam", "timber"),
    ("stone", "stone"),
    ("masonry", "stone"),
)

#: IFC classes that are never a part to lift, with the reason in words.
NOT_PARTS: tuple[tuple[str, str], ...] = (
    ("IfcFeatureElement", "an opening or a feature, not a part"),
    ("IfcDistributionElement", "a building service, not structure"),
    ("IfcFurnishingElement", "furniture, not structure"),
    ("IfcVirtualElement", "a virtual element with no body"),
)


def _open(data: bytes) -> Any:
    import ifcopenshell

    try:
        f = ifcopenshell.file.from_string(data.decode("utf-8", errors="replace"))
        f.by_type("IfcRoot")  # a file without a schema raises only here
        return f
    except Exception as exc:  # ifcopenshell raises its own Error, RuntimeError or ValueError
        raise SchemaError(
            f"the IFC file cannot be read ({type(exc).__name__}: {exc})",
            field="file",
            code="ifc-unreadable",
        ) from exc


def _psets(el: Any) -> dict[str, Any]:
    """Every property and quantity of an element (or material), flattened by name."""
    import ifcopenshell.util.element as ue

    out: dict[str, Any] = {}
    for props in ue.get_psets(el).values():
        out.update({k: v for k, v in props.items() if k != "id"})
    return out


def _weight(el: Any) -> float | None:
    props = _psets(el)
    for key in ("NetWeight", "GrossWeight", "Mass", "Weight"):
        value = props.get(key)
        if isinstance(value, int | float) and value > 0:
            return float(value)
    return None


def _material(el: Any) -> tuple[str | None, float | None]:
    """(material of the density table, density) of an element's IFC material."""
    import ifcopenshell.util.element as ue

    mat = ue.get_material(el, should_skip_usage=True)
    if mat is None:
        return None, None
    if not hasattr(mat, "Name") or mat.is_a() not in ("IfcMaterial",):
        layers = ue.get_materials(el)
        mat = layers[0] if layers else None
    if mat is None:
        return None, None
    density = _psets(mat).get("MassDensity")
    name = str(mat.Name or "").lower()
    known = next((m for word, m in MATERIAL_WORDS if word in name), None)
    if isinstance(density, int | float) and density > 0:
        return known or (name or None), float(density)
    return known, None


def _mesh(settings: Any, el: Any) -> tuple[np.ndarray, np.ndarray] | None:
    import ifcopenshell.geom
    import ifcopenshell.util.shape as us

    if not getattr(el, "Representation", None):
        return None
    try:
        shape: Any = ifcopenshell.geom.create_shape(settings, el)
    except RuntimeError:
        return None
    V = np.asarray(us.get_vertices(shape.geometry), dtype=np.float64).reshape(-1, 3)
    F = np.asarray(us.get_faces(shape.geometry), dtype=np.int64).reshape(-1, 3)
    return (V, F) if len(V) and len(F) else None


def _merge(meshes: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """One solid of an assembly's parts: their union (manifold3d), so that parts that touch,
    as a plate on its beams, make one closed body with the right volume and centre of mass;
    the parts side by side where the union fails."""
    import trimesh

    bodies = [trimesh.Trimesh(v, f, process=True) for v, f in meshes]
    if len(bodies) > 1 and all(b.is_volume for b in bodies):
        try:
            union = trimesh.boolean.union(bodies, engine="manifold")
            if union.is_volume and len(union.faces):
                return np.asarray(union.vertices, float), np.asarray(union.faces, np.int64)
        except (ValueError, RuntimeError, ImportError):
            pass
    V, F, n = [], [], 0
    for v, f in meshes:
        V.append(v)
        F.append(f + n)
        n += len(v)
    return np.concatenate(V), np.concatenate(F)


def _parts(el: Any) -> list[Any]:
    import ifcopenshell.util.element as ue

    return list(ue.get_decomposition(el))


def _label(el: Any) -> str:
    return f"{el.is_a()} {el.Name or el.GlobalId!r}"


def from_ifc(data: bytes, content_hash: str) -> RawDesign:
    """An IFC-SPF file: its elements as a crane lifts them."""
    import ifcopenshell.geom

    f = _open(data)
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    warnings: list[str] = []
    skipped: list[str] = []
    elements: list[RawElement] = []
    taken: set[int] = set()  # entity ids of the parts merged into an assembly

    candidates = sorted(f.by_type("IfcElement"), key=lambda e: e.id())
    for el in candidates:  # an assembly's parts may come before it in the file
        if el.is_a("IfcElementAssembly") and el.id() not in taken:
            taken.update(p.id() for p in _parts(el))
    for el in candidates:
        if el.id() in taken:
            continue
        reason = next((why for cls, why in NOT_PARTS if el.is_a(cls)), None)
        if reason:
            skipped.append(f"{_label(el)}: {reason}")
            continue
        parts = [p for p in _parts(el) if p.is_a("IfcElement")]
        if el.is_a("IfcElementAssembly"):
            meshes = [m for m in (_mesh(settings, x) for x in [el, *parts]) if m is not None]
            if not meshes:
                skipped.append(f"{_label(el)}: an assembly whose parts have no geometry")
                continue
            kinds = Counter(p.is_a() for p in parts)
            warnings.append(
                f"merged {_label(el)} ({el.GlobalId}): {len(parts)} part(s) lifted as one "
                f"rigid element ({', '.join(f'{n} {k}' for k, n in sorted(kinds.items()))})"
            )
            masses = [_weight(p) for p in parts]
            mass = _weight(el) or (sum(m for m in masses if m) if all(masses) else None)
            elements.append(_element(el, _merge(meshes), mass))
            continue
        if parts and all(p.is_a("IfcBuildingElementPart") for p in parts):
            skipped.append(
                f"{_label(el)}: its {len(parts)} IfcBuildingElementPart(s) are the elements"
            )
            continue  # the parts come on their own in the loop, each one a block
        mesh = _mesh(settings, el)
        if mesh is None:
            skipped.append(f"{_label(el)} ({el.GlobalId}): no body geometry")
            continue
        elements.append(_element(el, mesh, _weight(el)))
    if skipped:
        warnings.append(f"skipped {len(skipped)} IFC element(s): " + "; ".join(skipped[:20]))
    if not elements:
        raise MeshError(
            "the IFC file holds no building element with geometry",
            field="file",
            code="mesh-empty",
        )
    project = next(iter(f.by_type("IfcProject")), None)
    name = str(getattr(project, "Name", None) or "design")[:200]
    return RawDesign(
        name=name,
        elements=elements,
        source_format="ifc",
        units="m",  # ifcopenshell's geometry is in metres, whatever the file's unit
        up_axis="z",
        material=K.DEFAULT_MATERIAL,
        structure=StructureSpec(joint_model="dry"),
        metadata={"schema": f.schema},
        warnings=warnings,
        content_hash=content_hash,
        stated=frozenset({"up_axis"}),  # IFC's world is Z-up by definition
        material_reason="the IFC elements name no material we know",
    )


def _element(el: Any, mesh: tuple[np.ndarray, np.ndarray], mass: float | None) -> RawElement:
    material, density = _material(el)
    support = _psets(el).get("IsSupport")
    return RawElement(
        id=str(el.GlobalId),
        name=str(el.Name or el.GlobalId),
        vertices=mesh[0],
        faces=mesh[1],
        T_file_element=None,
        field=f"#{el.id()} {el.is_a()}",
        mass=mass,
        density=density,
        material=material,
        support=bool(support) if isinstance(support, bool | int) else False,
    )
