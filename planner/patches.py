"""The planar patches of an element: its triangles grouped into faces, one fitted plane each.

Exported meshes are not clean: a face that should be planar is a twisted quad or a fan whose
vertices sit a millimetre or more off its plane. Triangles are grouped by region growing over
shared edges: a triangle joins a patch when its normal is within ``patch_angle`` of the
patch's and its vertices within ``patch_distance`` of the patch's plane; each patch's plane is
the area-weighted least-squares fit (the principal axes of its triangles' area distribution).
Contacts (:mod:`planner.contacts`) are then found between patches, not triangles.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from shapely.geometry import MultiPolygon, Polygon

from planner.contact_config import ContactConfig
from planner.design import Array, Element


@dataclass(eq=False)
class Patches:
    """The planar patches of one element at its target pose, with outlines made on demand.

    Attributes:
        normals: (p, 3) outward unit normals of the fitted planes.
        centres: (p, 3) area centroids of the patches (on their fitted planes).
        u, v: (p, 3) in-plane bases, ``u × v = normal``.
        radii: (p,) largest distance of a patch's vertices from its centre.
        residuals: (p,) largest distance of a patch's vertices from its fitted plane.
        areas: (p,) patch areas, m².
        lo, hi: (p, 3) bounds of each patch's vertices.
        groups: triangle indices of each patch.
        triangles: (m, 3, 3) the element's triangles, world frame.
    """

    normals: Array
    centres: Array
    u: Array
    v: Array
    radii: Array
    residuals: Array
    areas: Array
    lo: Array
    hi: Array
    groups: list[np.ndarray]
    triangles: Array
    _outlines: dict[int, Polygon | MultiPolygon] = field(default_factory=dict)

    @property
    def offsets(self) -> Array:
        """(p,) plane offsets: ``normal · x = offset`` on each fitted plane."""
        return np.einsum("ij,ij->i", self.normals, self.centres)

    def outline(self, k: int) -> Polygon | MultiPolygon:
        """The outline of patch k: its triangles projected on its plane, in (u, v) coordinates
        about its centre."""
        if k not in self._outlines:
            d = self.triangles[self.groups[k]] - self.centres[k]
            uv = np.stack([d @ self.u[k], d @ self.v[k]], axis=-1)
            polys = [Polygon(t) for t in uv]
            self._outlines[k] = shapely.union_all([p for p in polys if p.area > 1e-12]).buffer(0)
        return self._outlines[k]


def bases(n: Array) -> tuple[Array, Array]:
    """(f, 3) in-plane unit vectors u, v for unit normals n (f, 3), with ``u × v = n``."""
    a = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(n, a)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(n, u)


def _fit(label: np.ndarray, k: int, tri: Array, normals: Array, area: Array) -> tuple[Array, Array]:
    """Least-squares planes of k groups of triangles (``label``: (m,) group of each): (k, 3)
    unit normals, turned along the group's area-weighted triangle normals, and (k, 3) area
    centroids. The plane is the principal axis of least spread of the group's area."""
    g = tri.mean(axis=1)
    d = tri - g[:, None]
    # Second moment of each triangle about the origin: its own covariance (a uniform
    # triangle's is the sum of d dᵀ over its corners, over 12) plus its centroid's.
    M2 = np.einsum("kai,kaj->kij", d, d) / 12 + g[:, :, None] * g[:, None, :]
    W = np.bincount(label, area, k)
    C = np.stack([np.bincount(label, area * g[:, i], k) for i in range(3)], axis=1) / W[:, None]
    S = np.zeros((k, 3, 3))
    np.add.at(S, label, area[:, None, None] * M2)
    S = S / W[:, None, None] - C[:, :, None] * C[:, None, :]
    _, vecs = np.linalg.eigh(S)
    n = vecs[:, :, 0]
    hint = np.zeros((k, 3))
    np.add.at(hint, label, area[:, None] * normals)
    n *= np.where(np.einsum("ij,ij->i", n, hint) < 0, -1.0, 1.0)[:, None]
    return n, C


def _adjacency(faces: np.ndarray) -> np.ndarray:
    """(e, 2) pairs of triangles (rows of ``faces`` (m, 3)) that share an edge."""
    edges = np.sort(faces[:, [[0, 1], [1, 2], [2, 0]]], axis=2).reshape(-1, 2)
    owner = np.repeat(np.arange(len(faces)), 3)
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    edges, owner = edges[order], owner[order]
    same = np.all(edges[1:] == edges[:-1], axis=1)
    return np.stack([owner[:-1][same], owner[1:][same]], axis=1)


def _grow(
    members: np.ndarray,
    neighbours: dict[int, list[int]],
    tri: Array,
    normals: Array,
    area: Array,
    config: ContactConfig,
) -> list[list[int]]:
    """Split one smoothly connected set of triangles into planar patches by region growing,
    largest triangles first; the plane is refitted each time a patch gains a triangle."""
    cos_tol = np.cos(config.patch_angle)
    g = tri.mean(axis=1)
    d = tri - g[:, None]
    M2 = np.einsum("kai,kaj->kij", d, d) / 12 + g[:, :, None] * g[:, None, :]
    free = set(members.tolist())
    out = []
    for seed in members[np.argsort(-area[members], kind="stable")].tolist():
        if seed not in free:
            continue
        free.discard(seed)
        patch = [seed]
        w, wg, wm = area[seed], area[seed] * g[seed], area[seed] * M2[seed]
        n, c = normals[seed], g[seed]
        frontier = [t for t in neighbours.get(seed, []) if t in free]
        while frontier:
            t = frontier.pop()
            if t not in free or normals[t] @ n < cos_tol:
                continue
            if np.abs((tri[t] - c) @ n).max() > config.patch_distance:
                continue
            free.discard(t)
            patch.append(t)
            w, wg, wm = w + area[t], wg + area[t] * g[t], wm + area[t] * M2[t]
            c = wg / w
            fitted = np.linalg.eigh(wm / w - np.outer(c, c))[1][:, 0]
            n = fitted if fitted @ n >= 0 else -fitted
            frontier += [s for s in neighbours.get(t, []) if s in free]
        out.append(patch)
    return out


def element_patches(element: Element, config: ContactConfig) -> Patches:
    """The planar patches of an element at its target pose."""
    V = element.vertices_world
    # Fitted about the element's own centre: moments about the world origin would lose their
    # digits to cancellation ten metres out.
    ref = V.mean(axis=0)
    tri = V[element.faces] - ref  # (m, 3, 3)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    keep = area2 > 2e-12
    tri, cross, area2 = tri[keep], cross[keep], area2[keep]
    normals = cross / area2[:, None]
    area = area2 / 2
    m = len(tri)
    # The loader merged equal vertices (trimesh), so triangles of one face share edges even
    # when the export repeated each triangle's corners.
    pairs = _adjacency(element.faces[keep])
    cos_tol = np.cos(config.patch_angle)
    smooth = pairs[np.einsum("ij,ij->i", normals[pairs[:, 0]], normals[pairs[:, 1]]) >= cos_tol]
    graph = coo_matrix((np.ones(len(smooth)), (smooth[:, 0], smooth[:, 1])), shape=(m, m))
    k, label = connected_components(graph, directed=False)
    n, c = _fit(label, k, tri, normals, area)
    # A smoothly connected region is one patch when its fitted plane holds all its triangles.
    off = np.abs(np.einsum("kai,ki->ka", tri - c[label][:, None], n[label])).max(axis=1)
    worst = np.zeros(k)
    np.maximum.at(worst, label, off)
    bent = np.zeros(k, dtype=bool)
    np.logical_or.at(bent, label, np.einsum("ij,ij->i", normals, n[label]) < cos_tol)
    bad = np.flatnonzero((worst > config.patch_distance) | bent)
    if len(bad):
        neighbours: dict[int, list[int]] = {}
        for a, b in smooth.tolist():
            neighbours.setdefault(a, []).append(b)
            neighbours.setdefault(b, []).append(a)
        for r in bad:
            split = _grow(np.flatnonzero(label == r), neighbours, tri, normals, area, config)
            for p in split[1:]:
                label[p] = k
                k += 1
        n, c = _fit(label, k, tri, normals, area)
    order = np.argsort(label, kind="stable")
    groups = np.split(order, np.flatnonzero(np.diff(label[order])) + 1)
    corners = tri.reshape(-1, 3)
    at = np.repeat(label, 3)
    lo, hi, radii, residuals = (
        np.full((k, 3), np.inf),
        np.full((k, 3), -np.inf),
        np.zeros(k),
        np.zeros(k),
    )
    np.minimum.at(lo, at, corners)
    np.maximum.at(hi, at, corners)
    np.maximum.at(radii, at, np.linalg.norm(corners - c[at], axis=1))
    np.maximum.at(residuals, at, np.abs(np.einsum("ij,ij->i", corners - c[at], n[at])))
    u, v = bases(n)
    return Patches(
        normals=n,
        centres=c + ref,
        u=u,
        v=v,
        radii=radii,
        residuals=residuals,
        areas=np.bincount(label, area, k).astype(float),
        lo=lo + ref,
        hi=hi + ref,
        groups=groups,
        triangles=tri + ref,
    )
