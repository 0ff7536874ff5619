"""The numbers of one NLP instance: element and obstacle data packed into parameter blocks.

Hulls come from :class:`planner.scene.Scene` (the geometry coal checks); padding follows
:mod:`planner.nlp.construction`: missing faces become planes ``PAD`` behind the polytope that
never bind, missing vertices repeat the first, empty obstacle slots hold a plane set that puts
everything ``PAD`` away (robots) or an ``active = 0`` flag (separating planes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.design import Design
from planner.hull import Hull
from planner.nlp.construction import PAD, NlpShape
from planner.scene import Scene

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Polytope:
    """A convex obstacle in the world frame.

    Attributes:
        name: scene name (``element:ID`` or ``keep-out:NAME``).
        planes: (f, 4) face planes ``[n, d]`` (inside ``n·x <= d``), largest faces first.
        vertices: (v, 3) vertices.
        box: (2, 3) bounding box.
    """

    name: str
    planes: Array
    vertices: Array
    box: Array


def nlp_planes(hull: Hull, n_faces: int | None = None) -> tuple[Array, Array]:
    """The planes the NLPs bound an element by, in its frame, and their widths.

    The hull's faces (largest first), then as many of its extra supporting planes
    (:attr:`planner.hull.Hull.support`, width 0: nothing to touch) as ``n_faces`` leaves
    room for: more planes only tighten the bound max_i min(n_i·a − d_i, n_i·b − d_i) on a
    segment's distance, and they ride in slots the compiled NLP already has.
    """
    n = len(hull.planes) + len(hull.support) if n_faces is None else n_faces
    faces = hull.planes[:n]
    extra = hull.support[: max(0, n - len(faces))]
    widths = np.concatenate([hull.widths[: len(faces)], np.zeros(len(extra))])
    return np.concatenate([faces, extra]), widths


def hull_planes_world(hull: Hull, T_world_element: Array) -> Array:
    """(f, 4) the NLPs' planes of a hull (:func:`nlp_planes`) moved to the world."""
    planes, _ = nlp_planes(hull)
    return planes_world(planes, T_world_element)


def planes_world(planes: Array, T_world_element: Array) -> Array:
    """(f, 4) planes of an element's frame moved to the world."""
    R, p = T_world_element[:3, :3], T_world_element[:3, 3]
    n = planes[:, :3] @ R.T
    d = planes[:, 3] + n @ p
    return np.column_stack([n, d])


def element_polytope(scene: Scene, element_id: str, T_world_element: Array) -> Polytope:
    """An element's hull at a pose as a polytope."""
    hull = scene.hulls[element_id]
    V = hull.vertices @ T_world_element[:3, :3].T + T_world_element[:3, 3]
    return Polytope(
        f"element:{element_id}",
        hull_planes_world(hull, T_world_element),
        V,
        np.stack([V.min(axis=0), V.max(axis=0)]),
    )


def box_polytope(name: str, box: Array) -> Polytope:
    """An axis-aligned box (2, 3) as a polytope."""
    lo, hi = box
    planes = []
    for i in range(3):
        e = np.zeros(3)
        e[i] = 1.0
        planes += [np.append(e, hi[i]), np.append(-e, -lo[i])]
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    return Polytope(name, np.array(planes), corners, np.asarray(box, dtype=float))


def pad_planes(planes: Array, n_faces: int, k: float) -> tuple[Array, float]:
    """(n_faces, 4) planes (truncated to the largest, padded with non-binding ones) and the
    smooth-max bias ln(count)/k."""
    use = planes[:n_faces]
    out = np.zeros((n_faces, 4))
    out[: len(use)] = use
    # A padding plane 0·x <= PAD: its value -PAD never contributes to the smooth maximum.
    out[len(use) :, 3] = PAD
    return out, math.log(len(use)) / k


def pad_vertices(vertices: Array, n_vertices: int) -> Array:
    """(3, n_vertices) vertices, repeated to fill (or the extreme ones kept if too many)."""
    V = np.asarray(vertices, dtype=float)
    if len(V) > n_vertices:
        # Keep the vertices farthest from the centroid first: they carry the shape.
        order = np.argsort(-np.linalg.norm(V - V.mean(axis=0), axis=1))
        V = V[order[:n_vertices]]
    reps = np.concatenate([V, np.repeat(V[:1], n_vertices - len(V), axis=0)])
    return reps.T.copy()


def stock_pose(design: Design, scene: Scene, element_id: str) -> Array:
    """(4, 4) pose in which an element is delivered: its target orientation, centre of mass
    over the stock area's centre, lowest point on the stock floor (§V-C: one at a time)."""
    e = design.element(element_id)
    hull = scene.hulls[element_id]
    R = e.T_world_element[:3, :3]
    com_local = np.linalg.solve(R, e.com_world - e.T_world_element[:3, 3])
    V = hull.vertices @ R.T
    sc = np.asarray(design.site.stock_center, dtype=float)
    p = np.array([sc[0], sc[1], sc[2] - V[:, 2].min()]) - np.append(R[:2] @ com_local, 0.0)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


@dataclass(frozen=True, eq=False)
class ElementData:
    """The parameter values of one skeleton element.

    Attributes:
        id: element id.
        planes: (F, 4) padded hull planes in the element frame (largest face first).
        widths: (F,) inradius estimate of each of those faces (0 for padding), m.
        bias: smooth-max bias of those planes.
        vertices: (3, V) padded hull vertices in the element frame.
        com: (3,) centre of mass in the element frame.
        T_stock: (4, 4) pose at the stock area.
        T_target: (4, 4) target pose.
        target_top: highest point of the hull at the target (m).
        stock_z: height of the stock floor (m).
    """

    id: str
    planes: Array
    bias: float
    widths: Array
    vertices: Array
    com: Array
    T_stock: Array
    T_target: Array
    target_top: float
    stock_z: float


def element_data(
    design: Design, scene: Scene, element_id: str, shape: NlpShape, k: float
) -> ElementData:
    """The parameter values of an element for an NLP of ``shape``."""
    e = design.element(element_id)
    hull = scene.hulls[element_id]
    used, used_widths = nlp_planes(hull, shape.n_faces)
    planes, bias = pad_planes(used, shape.n_faces, k)
    T = e.T_world_element
    com = np.asarray(np.linalg.solve(T[:3, :3], e.com_world - T[:3, 3]), dtype=np.float64)
    Vw = hull.vertices @ T[:3, :3].T + T[:3, 3]
    widths = np.zeros(shape.n_faces)
    widths[: len(used_widths)] = used_widths
    return ElementData(
        element_id,
        planes,
        bias,
        widths,
        pad_vertices(hull.vertices, shape.n_vertices),
        com,
        stock_pose(design, scene, element_id),
        T.copy(),
        float(Vw[:, 2].max()),
        float(design.site.stock_center[2]),
    )


def element_params(j: int, d: ElementData) -> dict[str, Array]:
    """Parameter blocks ``elem/{j}/…`` of a skeleton element."""
    return {
        f"elem/{j}/planes": d.planes,
        f"elem/{j}/bias": np.array([[d.bias]]),
        f"elem/{j}/verts": d.vertices,
        f"elem/{j}/com": d.com.reshape(3, 1),
        f"elem/{j}/stock_R": d.T_stock[:3, :3],
        f"elem/{j}/stock_p": d.T_stock[:3, 3].reshape(3, 1),
        f"elem/{j}/target_R": d.T_target[:3, :3],
        f"elem/{j}/target_p": d.T_target[:3, 3].reshape(3, 1),
        f"elem/{j}/target_top": np.array([[d.target_top]]),
        f"elem/{j}/stock_z": np.array([[d.stock_z]]),
    }


def element_slot_params(obstacles: list[Polytope], shape: NlpShape) -> tuple[Array, Array]:
    """(3, SE·V) vertices and (SE, 1) activity flags of a carried element's obstacle slots."""
    SE, V = shape.element_slots, shape.n_vertices
    verts = np.zeros((3, SE * V))
    active = np.zeros((SE, 1))
    for s, ob in enumerate(obstacles[:SE]):
        verts[:, s * V : (s + 1) * V] = pad_vertices(ob.vertices, V)
        active[s, 0] = 1.0
    return verts, active


def separating_guess(
    element_vertices_world: Array,
    obstacles: list[Polytope],
    shape: NlpShape,
    element_normals_world: Array | None = None,
) -> Array:
    """(4, SE) separating planes between a carried element and its obstacle slots.

    For each obstacle the best of a few directions: the obstacle's face normals, the
    element's own (reversed; ``element_normals_world``, (f, 3)) and the line between the
    centroids — the one along which the element's vertices lie farthest beyond the
    obstacle's (for two disjoint convex polytopes a face normal separates them unless an
    edge–edge pair is nearest), the plane halfway between the two in that direction.
    The centroids' line alone left a placed neighbour's corner across the plane in most
    solves: rows IPOPT had to bring back first.
    """
    out = np.zeros((4, shape.element_slots))
    c_e = element_vertices_world.mean(axis=0)
    out[2] = 1.0
    own = np.zeros((0, 3)) if element_normals_world is None else -element_normals_world
    for s, ob in enumerate(obstacles[: shape.element_slots]):
        c_o = ob.vertices.mean(axis=0)
        w = c_e - c_o
        nw = np.linalg.norm(w)
        w = w / nw if nw > 1e-9 else np.array([0.0, 0.0, 1.0])
        W = np.concatenate([w[None], ob.planes[:, :3], own])
        W = W / np.maximum(np.linalg.norm(W, axis=1, keepdims=True), 1e-12)
        lo_e = (element_vertices_world @ W.T).min(axis=0)
        hi_o = (ob.vertices @ W.T).max(axis=0)
        best = int(np.argmax(lo_e - hi_o))
        out[:3, s] = W[best]
        out[3, s] = (lo_e[best] + hi_o[best]) / 2
    return out
