"""What the statics of §IV-C need on top of the design's contact graph.

The :class:`~planner.design.Design` already holds every contact's interfaces (polygon, normal,
centroid, area). Here they become force points and local frames: the vertices of each interface
polygon carry the dry contact forces, each with an orthonormal frame (n, u, v) in which the
friction pyramid is built, and each contact gets one reference point and frame where a connected
joint's wrench acts. Computed once per design and cached on it (a design is immutable).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.design import GROUND, Contact, Design

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]


def tangent_frame(n: Array) -> Array:
    """(3, 3) rows n, u, v: the unit normal and two unit tangents, right-handed.

    The tangent seed axis is the world axis least aligned with n, so the frame is well
    conditioned for every normal and the same normal always gives the same frame.
    """
    n = n / np.linalg.norm(n)
    seed = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = np.cross(n, seed)
    u /= np.linalg.norm(u)
    return np.stack([n, u, np.cross(n, u)])


@dataclass(frozen=True, eq=False)
class StaticsGeometry:
    """Force points and frames of one design's contacts (element–element, then ground).

    Attributes:
        ids: (n,) element ids in design order; row block i of the equilibrium belongs to ids[i].
        mass: (n,) kg.
        com: (n, 3) centres of mass, world.
        contacts: (m,) the design's element contacts followed by its ground contacts.
        contact_a: (m,) element index of each contact's ``a``.
        contact_b: (m,) element index of ``b``, -1 for the ground.
        contact_point: (m, 3) reference point of a contact: its interfaces' area-weighted centroid.
        contact_frame: (m, 3, 3) rows n (a → b), u, v at the reference point.
        vertex_point: (V, 3) every interface polygon vertex: the dry force points.
        vertex_frame: (V, 3, 3) rows n (a → b), u, v of the vertex's interface.
        vertex_contact: (V,) index of the vertex's contact.
        support_point: (P, 3) where a temporary support may push or pull on an element: its
            centre of mass and its extreme vertices along ±x, ±y, ±z (a prop or a grip
            acts on the surface; these span every wrench).
        support_owner: (P,) element index of each support point.
        length_scale: median element diagonal, m: the lever arm that scales moment rows.
        mass_scale: median element mass, kg: the weight that scales force rows.
    """

    ids: tuple[str, ...]
    mass: Array
    com: Array
    contacts: tuple[Contact, ...]
    contact_a: IntArray
    contact_b: IntArray
    contact_point: Array
    contact_frame: Array
    vertex_point: Array
    vertex_frame: Array
    vertex_contact: IntArray
    support_point: Array
    support_owner: IntArray
    length_scale: float
    mass_scale: float

    @property
    def n_elements(self) -> int:
        """Number of elements."""
        return len(self.ids)

    @property
    def n_contacts(self) -> int:
        """Number of contacts, ground contacts included."""
        return len(self.contacts)


def _reference(contact: Contact) -> tuple[Array, Array]:
    """A contact's reference point and normal: area-weighted over its interfaces."""
    areas = np.array([i.area for i in contact.interfaces])
    points = np.stack([i.point for i in contact.interfaces])
    normals = np.stack([i.normal for i in contact.interfaces])
    # Stand-in joint interfaces have no area: weigh them equally instead.
    w = areas if areas.sum() > 0 else np.ones(len(areas))
    n = (normals * w[:, None]).sum(axis=0)
    if np.linalg.norm(n) < 1e-9:  # opposite patches cancel: keep the largest one's normal
        n = normals[int(np.argmax(w))]
    return (points * w[:, None]).sum(axis=0) / w.sum(), n / np.linalg.norm(n)


def statics_geometry(design: Design) -> StaticsGeometry:
    """The statics geometry of a design, computed once and kept on the design."""
    return design.memo(statics_geometry, lambda: _statics_geometry(design))


def _statics_geometry(design: Design) -> StaticsGeometry:
    index = design.index
    contacts = tuple(design.contacts) + tuple(design.ground_contacts)
    points, frames, owner = [], [], []
    ref_p, ref_f = [], []
    for k, c in enumerate(contacts):
        for iface in c.interfaces:
            frame = tangent_frame(iface.normal)
            # A joint's stand-in patch is a single point; its force acts at the centroid.
            poly = iface.polygon if len(iface.polygon) >= 3 else iface.point[None]
            points.append(poly)
            frames.append(np.repeat(frame[None], len(poly), axis=0))
            owner.append(np.full(len(poly), k))
        p, n = _reference(c)
        ref_p.append(p)
        ref_f.append(tangent_frame(n))
    sup_p, sup_o = [], []
    for i, e in enumerate(design.elements):
        V = e.vertices_world
        extreme = np.unique(np.concatenate([V.argmin(axis=0), V.argmax(axis=0)]))
        sup_p.append(np.concatenate([e.com_world[None], V[extreme]]))
        sup_o.append(np.full(1 + len(extreme), i))
    diag = [float(np.linalg.norm(e.aabb_world[1] - e.aabb_world[0])) for e in design.elements]
    geometry = StaticsGeometry(
        ids=tuple(e.id for e in design.elements),
        mass=np.array([e.mass for e in design.elements]),
        com=np.stack([e.com_world for e in design.elements]),
        contacts=contacts,
        contact_a=np.array([index[c.a] for c in contacts], dtype=np.int64),
        contact_b=np.array([-1 if c.b == GROUND else index[c.b] for c in contacts], dtype=np.int64),
        contact_point=np.stack(ref_p) if ref_p else np.zeros((0, 3)),
        contact_frame=np.stack(ref_f) if ref_f else np.zeros((0, 3, 3)),
        vertex_point=np.concatenate(points) if points else np.zeros((0, 3)),
        vertex_frame=np.concatenate(frames) if frames else np.zeros((0, 3, 3)),
        vertex_contact=np.concatenate(owner).astype(np.int64) if owner else np.zeros(0, np.int64),
        support_point=np.concatenate(sup_p),
        support_owner=np.concatenate(sup_o).astype(np.int64),
        length_scale=float(np.median(diag)),
        mass_scale=float(np.median([e.mass for e in design.elements])),
    )
    return geometry
