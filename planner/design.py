"""The design: elements with their target poses, the site, and the contacts between them.

This is the goal g = {(q_i, p_i)} of the paper (§III): every element's final pose, plus what
the planner needs from geometry — mass and centre of mass, which elements touch which
(the contact graph with each interface's polygon, plane and area), and which stand on the
ground. A :class:`Design` is immutable and in metres, z up, quaternions wxyz; loaders in
:mod:`planner.formats` turn files into one (:func:`load_design`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np
from numpy.typing import NDArray

from planner.contact_config import ContactConfig
from planner.geometry import apply

T = TypeVar("T")
Array = NDArray[np.float64]

#: The id that stands for the ground in a contact (``Contact.b``).
GROUND = "@ground"

ContactKind = Literal["face", "joint"]
JointModel = Literal["dry", "connected"]


@dataclass(frozen=True, eq=False)
class Element:
    """One building element at its target pose.

    Attributes:
        id: unique id from the file.
        name: human-readable name.
        vertices: (n, 3) mesh vertices in the element frame, metres.
        faces: (m, 3) triangle vertex indices.
        T_world_element: (4, 4) target pose: world point = T @ element point.
        mass: kg.
        volume: m³ (of the closed mesh, or of its convex hull when the mesh is open).
        com_world: (3,) centre of mass at the target pose.
        material: material name.
        marked_support: the file marks it as a support (foundation, or on the ground already).
        on_ground: it has a face resting on the ground plane.
    """

    id: str
    name: str
    vertices: Array
    faces: NDArray[np.int64]
    T_world_element: Array
    mass: float
    volume: float
    com_world: Array
    material: str
    marked_support: bool
    on_ground: bool

    @property
    def support(self) -> bool:
        """Stands from the start without other elements: marked, or resting on the ground."""
        return self.marked_support or self.on_ground

    @cached_property
    def vertices_world(self) -> Array:
        """(n, 3) mesh vertices at the target pose."""
        return apply(self.T_world_element, self.vertices)

    @cached_property
    def aabb_world(self) -> Array:
        """(2, 3) lower and upper corner of the axis-aligned box at the target pose."""
        V = self.vertices_world
        return np.stack([V.min(axis=0), V.max(axis=0)])


@dataclass(frozen=True, eq=False)
class Interface:
    """One planar contact patch between two elements (or an element and the ground).

    Attributes:
        polygon: (k, 3) vertices of the contact polygon, world frame, counter-clockwise about
            ``normal``; for a joint with no face contact, the corners of the overlap's section.
        normal: (3,) unit normal pointing from element ``a`` into element ``b``.
        point: (3,) centroid of the polygon.
        area: m².
        gap: signed distance (m) between the two faces' fitted planes at ``point``, along
            ``normal``: positive where they stand apart, negative where they overlap; 0 for
            the ground and for a joint's section.
    """

    polygon: Array
    normal: Array
    point: Array
    area: float
    gap: float = 0.0


@dataclass(frozen=True, eq=False)
class Contact:
    """Two elements that touch (or an element and the ground, with ``b == GROUND``).

    Attributes:
        a, b: element ids (``a < b`` for element pairs).
        kind: ``face`` (coplanar faces bearing on each other) or ``joint`` (a declared
            or overlapping connection whose joinery the meshes do not model).
        interfaces: the planar patches; several when the faces meet in more than one plane.
        model: how the statics treat it: ``dry`` or ``connected``.
        joint_type: the declared joint's type, when there is one.
        depth: how deep the two solids overlap (m, the overlap's mean thickness), 0 when they
            only touch; at most the overlap tolerance of the design's ``contact_config``,
            unless the contact is a joint.
    """

    a: str
    b: str
    kind: ContactKind
    interfaces: tuple[Interface, ...]
    model: JointModel
    joint_type: str | None = None
    depth: float = 0.0

    @property
    def area(self) -> float:
        """Total contact area, m²."""
        return float(sum(i.area for i in self.interfaces))


@dataclass(frozen=True)
class ContactListCheck:
    """The file's own contact list against the contacts the geometry gives.

    Attributes:
        listed: how many pairs the file lists.
        found: how many pairs the geometry gives (at the design's tolerances).
        only_in_file: pairs (a < b) the file lists that the geometry finds no contact for.
        only_in_geometry: pairs the geometry finds that the file does not list.
        used: which of the two the design's contact graph is: ``geometry`` or ``file``.
        loosened: with ``used == "file"``, listed pairs whose interfaces were found only at the
            looser tolerances (:meth:`planner.contact_config.ContactConfig.loosened`).
        left_out: with ``used == "file"``, listed pairs with no interface even so: they are
            not in the graph.
    """

    listed: int
    found: int
    only_in_file: tuple[tuple[str, str], ...]
    only_in_geometry: tuple[tuple[str, str], ...]
    used: Literal["geometry", "file"] = "geometry"
    loosened: tuple[tuple[str, str], ...] = ()
    left_out: tuple[tuple[str, str], ...] = ()

    @property
    def agrees(self) -> bool:
        """The geometry gives exactly the file's pairs."""
        return not self.only_in_file and not self.only_in_geometry

    def summary(self) -> dict[str, Any]:
        """The comparison for ``montage validate`` and the API, every pair listed."""
        return {
            "listed": self.listed,
            "found": self.found,
            "agrees": self.agrees,
            "used": self.used,
            "only_in_file": [list(p) for p in self.only_in_file],
            "only_in_geometry": [list(p) for p in self.only_in_geometry],
            "loosened": [list(p) for p in self.loosened],
            "left_out": [list(p) for p in self.left_out],
        }


@dataclass(frozen=True)
class Box:
    """An axis-aligned box (keep-out zone), metres."""

    name: str
    min: tuple[float, float, float]
    max: tuple[float, float, float]


@dataclass(frozen=True)
class Site:
    """The construction site: ground, stock area, keep-out zones.

    Attributes:
        ground_z: height of the ground plane.
        stock_center: (x, y, z) centre of the stock area's floor, where elements are delivered.
        stock_size: (sx, sy) extent of the stock area.
        keep_out: boxes nothing may enter.
        center: (x, y) centre of the site (the design's footprint centre).
        radius: elements must lie within this distance of ``center``.
    """

    ground_z: float
    stock_center: tuple[float, float, float]
    stock_size: tuple[float, float]
    keep_out: tuple[Box, ...]
    center: tuple[float, float]
    radius: float


@dataclass(frozen=True)
class Structure:
    """Defaults of the statics (paper §IV-C): joint model and friction coefficient μ."""

    joint_model: JointModel = "dry"
    friction: float = 0.6


@dataclass(frozen=True)
class Assumed:
    """A parameter the file left out and the loader chose.

    Attributes:
        parameter: ``material``, ``density``, ``friction``, ``ground_z`` or ``up_axis``, as the
            loader's keyword (and the command line's flag) that sets it.
        value: what the loader took, in the loader's units (kg/m³, m).
        why: in words, what the file lacks and what the value stands for.
    """

    parameter: str
    value: str | float
    why: str


@dataclass(frozen=True, eq=False)
class Design:
    """A loaded, checked design.

    Attributes:
        name: design name.
        elements: the elements, in file order.
        contacts: element–element contacts, sorted by (a, b).
        ground_contacts: element–ground contacts (``b == GROUND``).
        site: the site.
        structure: statics defaults.
        robots: the design's robots block (robot file name and overrides), as given.
        source_format: ``bundle``, ``elements-json``, ``gltf`` or ``3dm``.
        content_hash: sha256 of the uploaded bytes (or of the folder's files).
        warnings: things the loader assumed or repaired, in words.
        metadata: free-form information from the file.
        contact_config: the tolerances the contacts were found with.
        contact_list: the file's own contact list against the geometry's, when the file has one.
        assumed: the parameters the loader chose because neither the file nor the caller gave
            them.
    """

    name: str
    elements: tuple[Element, ...]
    contacts: tuple[Contact, ...]
    ground_contacts: tuple[Contact, ...]
    site: Site
    structure: Structure
    robots: dict[str, Any] = field(default_factory=dict)
    source_format: str = "bundle"
    content_hash: str = ""
    warnings: tuple[str, ...] = ()
    metadata: dict[str, Any] = field(default_factory=dict)
    contact_config: ContactConfig = field(default_factory=ContactConfig)
    contact_list: ContactListCheck | None = None
    assumed: tuple[Assumed, ...] = ()

    @cached_property
    def _memo(self) -> dict[object, Any]:
        return {}

    def memo(self, key: object, make: Callable[[], T]) -> T:
        """What ``make()`` returns, computed once per design under ``key``.

        A design is immutable, so what other layers derive from it alone (the statics
        geometry) is kept on it and goes with it, rather than in module state. ``key`` names
        the owner (a type or a function) so two callers cannot collide.
        """
        memo = self._memo
        if key not in memo:
            memo[key] = make()
        return memo[key]

    @cached_property
    def index(self) -> dict[str, int]:
        """Position of each element id in :attr:`elements`."""
        return {e.id: i for i, e in enumerate(self.elements)}

    def element(self, element_id: str) -> Element:
        """The element with this id (KeyError when there is none)."""
        return self.elements[self.index[element_id]]

    @cached_property
    def neighbors(self) -> dict[str, tuple[str, ...]]:
        """For each element id, the ids of the elements it touches."""
        nb: dict[str, list[str]] = {e.id: [] for e in self.elements}
        for c in self.contacts:
            nb[c.a].append(c.b)
            nb[c.b].append(c.a)
        return {k: tuple(sorted(v)) for k, v in nb.items()}

    @cached_property
    def supports(self) -> tuple[str, ...]:
        """Ids of the elements that stand from the start (marked, or on the ground)."""
        return tuple(e.id for e in self.elements if e.support)

    @cached_property
    def components(self) -> tuple[tuple[str, ...], ...]:
        """Connected components of the contact graph, largest first."""
        parent = {e.id: e.id for e in self.elements}

        def find(x: str) -> str:
            while parent[x] != x:
                parent[x] = parent[parent[x]]
                x = parent[x]
            return x

        for c in self.contacts:
            parent[find(c.a)] = find(c.b)
        groups: dict[str, list[str]] = {}
        for e in self.elements:
            groups.setdefault(find(e.id), []).append(e.id)
        return tuple(sorted((tuple(g) for g in groups.values()), key=lambda g: (-len(g), g[0])))

    @cached_property
    def bbox(self) -> Array:
        """(2, 3) axis-aligned bounds of the whole design at its target poses."""
        boxes = np.stack([e.aabb_world for e in self.elements])
        return np.stack([boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)])

    @property
    def total_mass(self) -> float:
        """Sum of the elements' masses, kg."""
        return float(sum(e.mass for e in self.elements))

    def summary(self) -> dict[str, Any]:
        """Figures for ``montage validate`` and the API: counts, mass, bounds, graph."""
        degrees = [len(self.neighbors[e.id]) for e in self.elements]
        comps = self.components
        supported = sum(1 for comp in comps if any(self.element(i).support for i in comp))
        return {
            "name": self.name,
            "format": self.source_format,
            "elements": len(self.elements),
            "supports": len(self.supports),
            "on_ground": sum(1 for e in self.elements if e.on_ground),
            "marked_supports": sum(1 for e in self.elements if e.marked_support),
            "total_mass_kg": round(self.total_mass, 3),
            "bbox_min": [round(float(v), 4) for v in self.bbox[0]],
            "bbox_max": [round(float(v), 4) for v in self.bbox[1]],
            "contacts": len(self.contacts),
            "joints": sum(1 for c in self.contacts if c.kind == "joint"),
            "contact_area_m2": round(sum(c.area for c in self.contacts), 4),
            "components": len(comps),
            "components_with_support": supported,
            "largest_component": len(comps[0]) if comps else 0,
            "degree_min": min(degrees) if degrees else 0,
            "degree_mean": round(float(np.mean(degrees)), 3) if degrees else 0.0,
            "degree_max": max(degrees) if degrees else 0,
            "isolated": [e.id for e, d in zip(self.elements, degrees, strict=True) if d == 0],
            "ground_z": self.site.ground_z,
            "joint_model": self.structure.joint_model,
            "friction": self.structure.friction,
            "tolerances": self.contact_config.summary(),
            "overlaps": [
                {"a": c.a, "b": c.b, "kind": c.kind, "depth_mm": round(c.depth * 1e3, 1)}
                for c in sorted(self.contacts, key=lambda c: (-c.depth, c.a, c.b))
                if round(c.depth * 1e3, 1) > 0  # what a tenth of a millimetre shows
            ],
            "contact_list": self.contact_list.summary() if self.contact_list else None,
            "assumed": [
                {"parameter": a.parameter, "value": a.value, "why": a.why} for a in self.assumed
            ],
            "warnings": list(self.warnings),
        }


def load_design(source: str | Path | bytes, **options: Any) -> Design:
    """Load and check a design from a path (ZIP, folder, GLB/glTF, 3DM) or uploaded bytes.

    Keyword options are those of :class:`planner.formats.load.LoadOptions` (``filename`` for
    bytes, ``up_axis``, ``overlaps``, ``contacts``, limits) and the contact tolerances, the
    fields of :class:`planner.contact_config.ContactConfig` (``plane_tolerance``,
    ``angle_tolerance``, ``min_area``, ``overlap_tolerance``, ...). Raises a
    :class:`planner.errors.DesignError` that names the element and field when the input is bad.
    """
    from planner.formats.load import LoadOptions, load

    return load(source, LoadOptions.from_options(**options))
