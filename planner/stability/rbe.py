"""Dry contact: the rigid-block equilibrium (RBE) LP of ψ_statics (paper §IV-C, §V-D.3).

Every vertex of a dry interface polygon carries a contact force inside a linearised friction
cone, written as a non-negative combination of the pyramid's edges n + μ(cos θ_k u + sin θ_k v)
(Whiting et al. 2009; Frick et al. 2015, compas_rbe). A compression-only equilibrium is what a
stack of dry blocks can do; to measure *how far* a state is from one, each vertex may also pull
(a tension column along -n) at a cost, and the LP minimises the total tension. ψ_dry is that
minimum over the weight of the free parts: 0 for a state that stands, > 0 for one that needs
glue (or a hand) somewhere.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.stability.equilibrium import Array, Block, make_block, wrench_entries
from planner.stability.interfaces import StaticsGeometry

IntArray = NDArray[np.int64]


def friction_generators(frames: Array, mu: float, facets: int) -> Array:
    """(V, facets, 3) edges of the inscribed friction pyramid at vertices with frames (V, 3, 3).

    Each edge is n + μ t_k for unit tangents t_k evenly spaced about n: the edges lie on the
    cone, so every non-negative combination is inside it (a conservative linearisation).
    """
    theta = 2 * np.pi * np.arange(facets) / facets
    t = (
        np.cos(theta)[None, :, None] * frames[:, None, 1]
        + np.sin(theta)[None, :, None] * frames[:, None, 2]
    )
    return frames[:, None, 0] + mu * t


def dry_blocks(
    geom: StaticsGeometry, dry: NDArray[np.bool_], mu: float, facets: int
) -> tuple[Block, Block, IntArray, Array]:
    """Generator and tension columns of the dry contacts (``dry``: (m,) mask of contacts).

    Returns the generator block (facets columns per vertex, vertex-major), the tension block
    (one column per vertex), the (V_dry,) indices of the vertices used and their generators
    (V_dry, facets, 3). Forces are in units of the reference weight; a column's force acts on
    the contact's ``b`` and its opposite on ``a`` (normals point a → b, so compression is +n).
    """
    verts = np.flatnonzero(dry[geom.vertex_contact])
    contact = geom.vertex_contact[verts]
    point = geom.vertex_point[verts]
    frames = geom.vertex_frame[verts]
    gen = friction_generators(frames, mu, facets)
    nv = len(verts)
    a, b = geom.contact_a[contact], geom.contact_b[contact]

    gcols = np.arange(nv * facets)
    g_point = np.repeat(point, facets, axis=0)
    g_dir = gen.reshape(-1, 3)
    g_a, g_b = np.repeat(a, facets), np.repeat(b, facets)
    zero = np.zeros_like(g_dir)
    parts = [
        wrench_entries(geom, g_b, gcols, g_point, g_dir, zero, 1.0),
        wrench_entries(geom, g_a, gcols, g_point, g_dir, zero, -1.0),
    ]
    k = nv * facets
    generators = make_block(
        "dry",
        geom,
        parts,
        g_a,
        g_b,
        np.zeros(k),
        np.full(k, np.inf),
        np.repeat(contact, facets),
    )
    tcols = np.arange(nv)
    pull = -frames[:, 0]
    zero = np.zeros_like(pull)
    parts = [
        wrench_entries(geom, b, tcols, point, pull, zero, 1.0),
        wrench_entries(geom, a, tcols, point, pull, zero, -1.0),
    ]
    tension = make_block("tension", geom, parts, a, b, np.zeros(nv), np.full(nv, np.inf), contact)
    return generators, tension, verts, gen


def vertex_forces(gen: Array, lam: Array, tension: Array, normals: Array) -> Array:
    """(V, 3) force on each vertex's ``b`` body, in reference-weight units.

    Args:
        gen: (V, facets, 3) pyramid edges.
        lam: (V, facets) their non-negative multipliers.
        tension: (V,) tension along -n.
        normals: (V, 3) interface normals a → b.
    """
    return np.einsum("vk,vkc->vc", lam, gen) - tension[:, None] * normals
