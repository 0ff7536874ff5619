"""Headless preview pictures of sample designs: one colour per element, matplotlib 3-D.

Only each element's outer skin is drawn (a hollow cassette's cavity would show through the
painter's algorithm), without faces turned away from the camera or covered by another
element's face (joints), with a simple Lambert shading so the shape reads in a small picture.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import shapely
import trimesh
from numpy.typing import NDArray
from shapely.geometry import Polygon

from planner.samples._bundle import read_bundle
from planner.samples._types import GeneratedDesign

#: Direction of the light, from the scene towards it (normalised at use).
LIGHT = np.array([0.3, -0.5, 0.8])


def outer_skin(mesh: trimesh.Trimesh) -> NDArray[np.int64]:
    """Indices of the faces of a mesh's largest connected shell (its outer skin)."""
    labels = trimesh.graph.connected_component_labels(
        mesh.face_adjacency, node_count=len(mesh.faces)
    )
    best, best_size = 0, -1.0
    for label in np.unique(labels):
        pts = mesh.vertices[np.unique(mesh.faces[labels == label])]
        size = float(np.linalg.norm(np.ptp(pts, axis=0)))
        if size > best_size:
            best, best_size = int(label), size
    return np.flatnonzero(labels == best)


def _view_vector(elev: float, azim: float) -> NDArray[np.float64]:
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def render_preview(
    source: GeneratedDesign | str | Path,
    path: str | Path,
    *,
    elev: float = 28.0,
    azim: float = -60.0,
    size_px: int = 1000,
    title: str | None = None,
) -> None:
    """Render a design (generated, or a bundle ZIP) to a PNG, coloured per element.

    Args:
        source: a :class:`GeneratedDesign` or the path of a bundle written by this package.
        path: the PNG to write.
        elev: camera elevation (degrees above the ground plane).
        azim: camera azimuth (degrees from +x, counter-clockwise).
        size_px: width and height of the picture in pixels.
        title: caption; defaults to the design name and element count.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    if isinstance(source, GeneratedDesign):
        name, meshes = source.name, source.meshes
    else:
        spec, loaded = read_bundle(source)
        name, meshes = spec.get("name", Path(source).stem), loaded
    polys, colours = _faces(meshes, _view_vector(elev, azim), plt.get_cmap("tab20"))
    fig = plt.figure(figsize=(size_px / 100, size_px / 100), dpi=100)
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    ax.add_collection3d(Poly3DCollection(polys, facecolors=colours, edgecolors="none"))
    pts = polys.reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(min(lo[2], 0.0), hi[2])
    ax.set_box_aspect(tuple(np.maximum(hi - np.minimum(lo, [lo[0], lo[1], 0.0]), 1e-3)))
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(title or f"{name}: {len(meshes)} elements")
    fig.tight_layout()
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)


def _faces(
    meshes: Mapping[str, trimesh.Trimesh], view: NDArray[np.float64], cmap: object
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    light = LIGHT / np.linalg.norm(LIGHT)
    skins = [(mesh, outer_skin(mesh)) for mesh in meshes.values()]
    tris = np.concatenate([mesh.vertices[mesh.faces[faces]] for mesh, faces in skins])
    normals = np.concatenate([mesh.face_normals[faces] for mesh, faces in skins])
    owner = np.concatenate([np.full(len(faces), k) for k, (_, faces) in enumerate(skins)])
    keep = (normals @ view > 0) & ~_joints(tris, normals)
    base = np.array([cmap(k % 20)[:3] for k in owner[keep]])  # type: ignore[operator]
    shade = 0.45 + 0.55 * np.clip(normals[keep] @ light, 0.0, 1.0)
    return tris[keep], np.column_stack([shade[:, None] * base, np.ones(keep.sum())])


def _joints(tris: NDArray[np.float64], normals: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Triangles covered by coplanar, opposite faces (of other elements): hidden joints."""
    lead = np.argmax(np.abs(normals) > 1e-3, axis=1)
    sign = np.sign(normals[np.arange(len(normals)), lead])
    canon = normals * sign[:, None]
    offset = np.einsum("ij,ij->i", canon, tris[:, 0])
    planes: dict[bytes, list[int]] = {}
    for i, key in enumerate(np.round(np.column_stack([canon, offset]), 4) + 0.0):
        planes.setdefault(key.tobytes(), []).append(i)
    hidden = np.zeros(len(tris), dtype=bool)
    for members in planes.values():
        sides = {s: [i for i in members if sign[i] == s] for s in (-1.0, 1.0)}
        if not sides[-1.0] or not sides[1.0]:
            continue
        n = canon[members[0]]
        u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        flat = {i: Polygon(np.c_[tris[i] @ u, tris[i] @ v]) for i in members}
        for s, mine in sides.items():
            cover = shapely.union_all([flat[i] for i in sides[-s]])
            for i in mine:
                hidden[i] = flat[i].difference(cover).area <= 1e-6 * flat[i].area + 1e-12
    return hidden
