"""Connected interfaces: joints that carry tension and moment up to a capacity (§IV-C, §V-D.3).

A bolted or glued joint between two parts transmits a full wrench at the contact's reference
point: a force (n, u, v) and a moment (n, u, v) in the contact frame, bounded by the config's
capacities (compression through the bearing is unbounded). How a redundant structure shares its
load among the joints is the elastic distribution of :mod:`planner.stability.elastic`; the
paper's ψ_statics is then the sum of the joint moments' magnitudes divided by |U ∪ W|. The
state stands when that distribution stays within capacity (or, with plastic redistribution,
when some equilibrium does: an LP over these columns with their capacities as bounds).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.config import StabilityConfig
from planner.stability.equilibrium import Array, Block, make_block, wrench_entries
from planner.stability.interfaces import StaticsGeometry

IntArray = NDArray[np.int64]


def scaled_capacities(geom: StaticsGeometry, config: StabilityConfig, gravity: float) -> Array:
    """(6,) capacities of the columns (f_n, f_u, f_v, m_n, m_u, m_v) in scaled units."""
    force = gravity * geom.mass_scale
    moment = force * geom.length_scale
    return np.array(
        [
            config.tension_capacity / force,
            config.shear_capacity / force,
            config.shear_capacity / force,
            config.torsion_capacity / moment,
            config.moment_capacity / moment,
            config.moment_capacity / moment,
        ]
    )


def connected_block(geom: StaticsGeometry, connected: NDArray[np.bool_], caps: Array) -> Block:
    """Six wrench columns per connected contact (``connected``: (m,) mask), contact-major.

    Columns 0–2 are forces along the contact frame's n, u, v in units of the reference weight,
    columns 3–5 moments about n, u, v in units of weight × length scale; all act on ``b`` and
    their opposite on ``a``. Bounds are the capacities, except compression (+n), which the
    bearing carries without limit.
    """
    contacts = np.flatnonzero(connected)
    m = len(contacts)
    frames = geom.contact_frame[contacts]  # (m, 3, 3)
    dirs = np.concatenate([frames, frames], axis=1).reshape(-1, 3)  # (6m, 3)
    is_force = np.tile(np.array([1, 1, 1, 0, 0, 0], bool), m)
    force = dirs * is_force[:, None]
    moment = dirs * (~is_force)[:, None] * geom.length_scale
    point = np.repeat(geom.contact_point[contacts], 6, axis=0)
    a = np.repeat(geom.contact_a[contacts], 6)
    b = np.repeat(geom.contact_b[contacts], 6)
    cols = np.arange(6 * m)
    parts = [
        wrench_entries(geom, b, cols, point, force, moment, 1.0),
        wrench_entries(geom, a, cols, point, force, moment, -1.0),
    ]
    upper = np.tile(caps, m)
    upper[0::6] = np.inf
    lower = -np.tile(caps, m)
    return make_block("connected", geom, parts, a, b, lower, upper, np.repeat(contacts, 6))


def contact_utilisation(x: Array, caps: Array) -> Array:
    """(k/6,) per contact: the largest |wrench component| / capacity, compression excluded.

    Args:
        x: (6 m,) wrench columns, contact-major.
        caps: (6,) capacities of (f_n, f_u, f_v, m_n, m_u, m_v).
    """
    w = x.reshape(-1, 6) / caps
    w[:, 0] = np.maximum(-w[:, 0], 0.0)  # only tension counts against f_n's capacity
    return np.abs(w).max(axis=1) if len(w) else np.zeros(0)
