"""What a reader hands to the builder: elements in file units and file axes, not yet checked."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planner.formats.schema import (
    JointSpec,
    RobotsSpec,
    SiteSpec,
    StructureSpec,
    Units,
    UpAxis,
)


@dataclass
class RawElement:
    """One element as read from a file.

    Attributes:
        id: element id.
        name: display name.
        vertices: (n, 3) in file units; in the element frame when ``T_file_element`` is given,
            else in world coordinates of the file.
        faces: (m, 3) triangles.
        T_file_element: (4, 4) pose in file units and axes, or None.
        field: where the element is in the file (``elements[3]``, ``node 'b000'``).
    """

    id: str
    name: str
    vertices: np.ndarray
    faces: np.ndarray
    T_file_element: np.ndarray | None
    field: str
    mass: float | None = None
    density: float | None = None
    material: str | None = None
    support: bool = False


@dataclass(frozen=True)
class ListedContact:
    """One entry of a file's own contact list (elements.json ``contacts``).

    Attributes:
        a, b: the element ids, as the file gives them.
        field: where the entry is in the file (``contacts[3]``).
        joint_type: the joint's type for a typed joint (timber), else None.
    """

    a: str
    b: str
    field: str
    joint_type: str | None = None


@dataclass
class RawDesign:
    """A design as read from a file, before units, axes, frames and contacts are settled."""

    name: str
    elements: list[RawElement]
    source_format: str
    units: Units = "m"
    up_axis: UpAxis = "z"
    material: str = "timber"
    density: float | None = None
    structure: StructureSpec = field(default_factory=StructureSpec)
    overlaps: str = "error"
    site: SiteSpec = field(default_factory=SiteSpec)
    robots: RobotsSpec = field(default_factory=RobotsSpec)
    joints: list[JointSpec] = field(default_factory=list)
    metadata: dict[str, object] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    content_hash: str = ""
    #: The file's own contact list, None when it has none.
    contact_list: list[ListedContact] | None = None
    #: The parameters the file (or the caller) states, of ``material``, ``density``,
    #: ``friction``, ``ground_z`` and ``up_axis``; the others are the loader's defaults, and the
    #: design lists them under ``assumed``.
    stated: frozenset[str] = frozenset()
    #: Why the default material is what it is, when the file names none.
    material_reason: str = ""
