"""From a :class:`RawDesign` to a checked :class:`~planner.design.Design`.

Converts units and the up axis, derives element frames where the file gives none (origin at
the volume centroid, axes along the principal axes of inertia), computes mass properties,
places the site, finds the contacts and checks that the design can stand.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import Literal

import numpy as np
import trimesh

from planner import constants as K
from planner.contact_config import ContactConfig
from planner.contacts import Geometry, detect_contacts, ground_contacts
from planner.design import Box, Design, Element, JointModel, Site, Structure
from planner.errors import GeometryError, MeshError, SchemaError
from planner.formats.assumed import assumptions
from planner.formats.contact_list import reconcile
from planner.formats.meshes import check_arrays
from planner.formats.raw import RawDesign, RawElement
from planner.geometry import T_ZUP_YUP, apply, invert, transform

Progress = Callable[[str, int, int], None]


def principal_frame(mesh: trimesh.Trimesh) -> np.ndarray:
    """T_world_element (4, 4) at the volume centroid, x along the axis of least inertia.

    Signs are fixed so that each axis's largest component is positive and the frame is
    right-handed; the same mesh always gives the same frame.
    """
    com = mesh.center_mass if mesh.is_volume else mesh.convex_hull.center_mass
    inertia = mesh.moment_inertia if mesh.is_volume else mesh.convex_hull.moment_inertia
    w, vecs = np.linalg.eigh(inertia)
    axes = vecs[:, np.argsort(w)]  # columns: least inertia first (longest direction)
    for k in range(2):
        if axes[np.argmax(np.abs(axes[:, k])), k] < 0:
            axes[:, k] *= -1
    axes[:, 2] = np.cross(axes[:, 0], axes[:, 1])
    return transform(axes, com)


def _check_solid(V: np.ndarray, raw: RawElement) -> None:
    """Refuse a mesh whose vertices span no volume (a sheet, a line, a point)."""
    centred = V - V.mean(axis=0)
    spans = np.linalg.svd(centred, compute_uv=False) / np.sqrt(len(V))
    if spans.min() < K.MIN_ELEMENT_THICKNESS:
        raise MeshError(
            "the mesh is degenerate: its vertices lie in a plane or on a line; an element needs "
            "a solid body",
            element=raw.id,
            field=f"{raw.field}.mesh",
            code="mesh-degenerate",
        )


def _element(raw: RawElement, design: RawDesign, warnings: list[str]) -> Element:
    scale = K.UNIT_SCALE[design.units]
    T_up = T_ZUP_YUP if design.up_axis == "y" else np.eye(4)
    V, F = check_arrays(raw.vertices, raw.faces, element=raw.id, field=f"{raw.field}.mesh")
    V = V * scale
    _check_solid(V, raw)
    if raw.T_file_element is not None:
        T = raw.T_file_element.copy()
        if not np.all(np.isfinite(T)):
            raise SchemaError("the pose is not finite", element=raw.id, field=f"{raw.field}.pose")
        T[:3, 3] *= scale
        T_world_element = T_up @ T
        V_local = V
        mesh = trimesh.Trimesh(V_local, F, process=True)
    else:
        V_world = apply(T_up, V)
        mesh_world = trimesh.Trimesh(V_world, F, process=True)
        T_world_element = principal_frame(mesh_world)
        V_local = apply(invert(T_world_element), V_world)
        mesh = trimesh.Trimesh(V_local, F, process=True)
    if len(mesh.faces) == 0 or mesh.area <= 0:
        raise MeshError(
            "the mesh is degenerate: its triangles have no area",
            element=raw.id,
            field=f"{raw.field}.mesh",
            code="mesh-degenerate",
        )
    watertight = mesh.is_volume
    solid = mesh if watertight else mesh.convex_hull
    if not watertight:
        warnings.append(
            f"element {raw.id!r}: the mesh is not closed; its volume and centre of mass are "
            "taken from its convex hull"
        )
    if solid.volume < K.MIN_ELEMENT_VOLUME:
        raise MeshError(
            f"the mesh is degenerate: its volume is {solid.volume:.3g} m³; an element needs "
            "a solid body",
            element=raw.id,
            field=f"{raw.field}.mesh",
            code="mesh-degenerate",
        )
    material = raw.material or design.material
    if raw.mass is not None:
        mass = raw.mass
    else:
        density = raw.density or design.density or K.MATERIAL_DENSITY.get(material)
        if density is None:
            raise SchemaError(
                f"material {material!r} has no known density; give 'density' or 'mass' "
                f"(known: {', '.join(sorted(K.MATERIAL_DENSITY))})",
                element=raw.id,
                field=f"{raw.field}.material",
                code="material-unknown",
            )
        mass = density * float(solid.volume)
    com_world = apply(T_world_element, np.asarray(solid.center_mass)[None])[0]
    return Element(
        id=raw.id,
        name=raw.name or raw.id,
        vertices=np.asarray(mesh.vertices, dtype=float),
        faces=np.asarray(mesh.faces, dtype=np.int64),
        T_world_element=T_world_element,
        mass=float(mass),
        volume=float(solid.volume),
        com_world=com_world,
        material=material,
        marked_support=raw.support,
        on_ground=False,
    )


def _site(design: RawDesign, elements: list[Element], warnings: list[str]) -> Site:
    scale = K.UNIT_SCALE[design.units]
    boxes = np.stack([e.aabb_world for e in elements])
    lo, hi = boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)
    spec = design.site
    if spec.ground_z is None:
        ground_z = float(lo[2]) + 0.0  # + 0.0 turns -0.0 into 0.0
        warnings.append(
            f"no ground height given: the ground is taken at the design's lowest point, "
            f"z = {ground_z:.3f} m"
        )
    else:
        ground_z = spec.ground_z * scale
    centre = (lo[:2] + hi[:2]) / 2
    half = float(np.linalg.norm(hi[:2] - lo[:2]) / 2)
    if spec.stock_area is not None:
        c = np.asarray(spec.stock_area.center) * scale
        stock_center = (float(c[0]), float(c[1]), float(c[2]))
        stock_size = (spec.stock_area.size[0] * scale, spec.stock_area.size[1] * scale)
    else:
        side = max(2.0, 0.15 * half)
        stock_center = (float(hi[0] + side + 1.0), float(centre[1]), ground_z)
        stock_size = (side, side)
    keep_out = tuple(
        Box(
            k.name,
            (k.min[0] * scale, k.min[1] * scale, k.min[2] * scale),
            (k.max[0] * scale, k.max[1] * scale, k.max[2] * scale),
        )
        for k in spec.keep_out
    )
    radius = (
        spec.radius * scale if spec.radius is not None else K.SITE_RADIUS_FACTOR * max(half, 1.0)
    )
    return Site(
        ground_z, stock_center, stock_size, keep_out, (float(centre[0]), float(centre[1])), radius
    )


def _check_far(elements: list[Element], site: Site) -> None:
    """An element far from all the others is a typo in its coordinates: name it."""
    centres = np.stack([e.aabb_world.mean(axis=0) for e in elements])
    med = np.median(centres, axis=0)
    spread = np.median(np.linalg.norm(centres - med, axis=1)) + 1.0
    for e, c in zip(elements, centres, strict=True):
        dist = float(np.linalg.norm(c - med))
        if dist > K.SITE_RADIUS_FACTOR * spread or dist > site.radius + spread:
            raise GeometryError(
                f"the element lies {dist:.1f} m from the rest of the design (most elements are "
                f"within {spread:.1f} m); check its coordinates and units",
                element=e.id,
                field="pose",
                code="element-outside-site",
            )


def build(
    design: RawDesign,
    *,
    tolerances: ContactConfig | None = None,
    contacts: Literal["geometry", "file"] = "geometry",
    progress: Progress | None = None,
) -> Design:
    """Check and convert a raw design; raises a :class:`~planner.errors.DesignError`.

    ``tolerances`` are those of contact detection (the defaults when None); ``contacts`` says
    whether the contact graph is the geometry's or the file's own list (``file``, which the
    design must have).
    """
    config = tolerances or ContactConfig()
    if contacts == "file" and design.contact_list is None:
        raise SchemaError(
            'contacts="file" asks for the file\'s own contact list, and this design has none '
            "(elements.json carries one as 'contacts', a COMPAS assembly as its graph's edges)",
            field="contacts",
            code="contact-list-missing",
        )
    warnings = list(design.warnings)
    seen: dict[str, str] = {}
    for raw in design.elements:
        if raw.id in seen:
            raise SchemaError(
                f"the id {raw.id!r} is used twice (also at {seen[raw.id]}); ids must be unique",
                element=raw.id,
                field=f"{raw.field}.id",
                code="duplicate-id",
            )
        seen[raw.id] = raw.field
    elements = []
    for n, raw in enumerate(design.elements):
        elements.append(_element(raw, design, warnings))
        if progress is not None and (n % 25 == 0 or n == len(design.elements) - 1):
            progress("elements", n + 1, len(design.elements))
    site = _site(design, elements, warnings)
    _check_far(elements, site)
    model: JointModel = design.structure.joint_model
    geo = Geometry(tuple(elements), config)
    grounded = ground_contacts(geo, site.ground_z, model)
    on_ground = {c.a for c in grounded}
    for e in elements:
        if e.aabb_world[0, 2] < site.ground_z - K.PENETRATION_TOLERANCE and not e.marked_support:
            raise GeometryError(
                f"the element reaches {1000 * (site.ground_z - e.aabb_world[0, 2]):.0f} mm below "
                f"the ground (z = {site.ground_z:.3f} m); raise it, lower the ground, or mark it "
                "as a support (a foundation)",
                element=e.id,
                field="pose",
                code="element-below-ground",
            )
    elements = [replace(e, on_ground=True) if e.id in on_ground else e for e in elements]
    ids = {e.id for e in elements}
    joints: dict[frozenset[str], tuple[str, JointModel | None]] = {}
    for n, j in enumerate(design.joints):
        for end in (j.a, j.b):
            if end not in ids:
                raise SchemaError(
                    f"the joint names element {end!r}, which the design does not have",
                    element=end,
                    field=f"joints[{n}]",
                    code="joint-unknown-element",
                )
        joints[frozenset((j.a, j.b))] = (j.type, j.model)
    geo.elements = tuple(elements)  # flagged on the ground; the same geometry
    graph = detect_contacts(
        geo,
        default_model=model,
        joints=joints,
        overlaps_are_joints=design.overlaps == "joints",
        progress=progress,
    )
    checked = None
    if design.contact_list is not None:
        graph, checked, notes = reconcile(
            geo,
            graph,
            design.contact_list,
            use_file=contacts == "file",
            joints=joints,
            overlaps_are_joints=design.overlaps == "joints",
            default_model=model,
        )
        warnings += notes
    found = {frozenset((c.a, c.b)) for c in graph}
    missing = [tuple(sorted(k)) for k in joints if k not in found]
    if missing:
        a, b = missing[0]
        warnings.append(
            f"{len(missing)} declared joint(s) do not touch in the meshes, e.g. {a!r}–{b!r}; "
            "they are left out of the contact graph"
        )
    if not any(e.support for e in elements):
        lowest = sorted(elements, key=lambda e: e.aabb_world[0, 2])[:3]
        raise GeometryError(
            f"no element is a support and none rests on the ground (z = {site.ground_z:.3f} m) "
            'with a face; mark the foundations as supports ("support": true, or '
            f"--support ID), or set the ground height. The lowest elements are "
            + ", ".join(f"{e.id!r} (z = {e.aabb_world[0, 2]:.3f} m)" for e in lowest),
            field="elements",
            code="no-support",
        )
    if not math.isfinite(site.ground_z):
        raise SchemaError("the ground height is not finite", field="site.ground_z")
    for e in elements:
        # The frame never moves an element: re-check that conversions kept it finite.
        if not np.all(np.isfinite(e.T_world_element)):
            raise SchemaError("the pose is not finite", element=e.id, field="pose")
    return Design(
        name=design.name,
        elements=tuple(elements),
        contacts=graph,
        ground_contacts=grounded,
        site=site,
        structure=Structure(model, design.structure.friction),
        robots=design.robots.model_dump(),
        source_format=design.source_format,
        content_hash=design.content_hash,
        warnings=tuple(warnings),
        metadata=dict(design.metadata),
        contact_config=config,
        contact_list=checked,
        assumed=assumptions(design, site.ground_z),
    )
