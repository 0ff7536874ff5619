"""The solved column values of a state and the contact forces they mean (paper §IV-C)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from planner.design import GROUND
from planner.stability.equilibrium import Array
from planner.stability.lp import LPSolution, LPStatus
from planner.stability.rbe import vertex_forces
from planner.stability.results import ContactForce

if TYPE_CHECKING:
    from planner.stability.model import StaticsModel

Mode = Literal["psi", "locate", "support"]


@dataclass(frozen=True, eq=False)
class StateSolution:
    """Column values of one solved state, split by block, in scaled units.

    Attributes:
        status: the LP's status (``optimal`` for an elastic KKT solve).
        dry: (V_dry · facets,) friction-pyramid multipliers, vertex-major.
        tension: (V_dry,) tension at each dry vertex.
        connected: (6 m_conn,) joint wrenches, contact-major (f_n, f_u, f_v, m_n, m_u, m_v).
        support: (P, 3) external force at each support point (geom.support_point), scaled.
        support_size: (n,) L1 size of the external help each element gets (its slack wrench
            plus its support-point forces), scaled.
        objective: the LP objective (0 for KKT).
        iterations: simplex iterations.
        seconds: solve time.
    """

    status: LPStatus
    dry: Array
    tension: Array
    connected: Array
    support: Array
    support_size: Array
    objective: float
    iterations: int
    seconds: float

    @classmethod
    def from_lp(cls, model: StaticsModel, sol: LPSolution) -> StateSolution:
        """Split an LP solution into blocks."""
        s = model.slices
        pairs = sol.x[s["support"]].reshape(-1, 3, 2)  # point, axis, sign
        n = model.geom.n_elements
        weights = pairs.sum(axis=(1, 2))
        size: Array = np.bincount(model.geom.support_owner, weights, minlength=n).astype(float)
        size += sol.x[s["slack"]].reshape(n, 12).sum(axis=1)
        return cls(
            sol.status,
            sol.x[s["dry"]],
            sol.x[s["tension"]],
            sol.x[s["connected"]],
            pairs[:, :, 0] - pairs[:, :, 1],
            size,
            sol.objective,
            sol.iterations,
            sol.seconds,
        )

    @classmethod
    def from_connected(cls, model: StaticsModel, x: Array, seconds: float) -> StateSolution:
        """A solution with only joint wrenches (the elastic KKT solve)."""
        s = model.slices
        nv = s["tension"].stop - s["tension"].start
        return cls(
            "optimal",
            np.zeros(s["dry"].stop - s["dry"].start),
            np.zeros(nv),
            x,
            np.zeros((len(model.geom.support_owner), 3)),
            np.zeros(model.geom.n_elements),
            0.0,
            0,
            seconds,
        )


class ForceBuilder:
    """Lists the contact forces of a solved state on demand (N, N·m, world)."""

    def __init__(self, model: StaticsModel, active: NDArray[np.bool_], sol: StateSolution):
        """Keep what is needed; nothing is computed until called."""
        self.model, self.active, self.sol = model, active, sol

    def __call__(self) -> tuple[ContactForce, ...]:
        """One :class:`ContactForce` per active contact, in contact order."""
        m, sol = self.model, self.sol
        geom = m.geom
        F, M = m.force_unit, m.moment_unit
        facets = m.config.friction_facets
        verts = m.dry_vertices
        normals = geom.vertex_frame[verts, 0]
        vf = vertex_forces(m.generators, sol.dry.reshape(-1, facets), sol.tension, normals) * F
        v_contact = geom.vertex_contact[verts]
        conn_pos = {int(c): j for j, c in enumerate(m.connected_contacts)}
        wrench = sol.connected.reshape(-1, 6)
        out = []
        for k in map(int, np.flatnonzero(self.active)):
            c = geom.contacts[k]
            p, frame = geom.contact_point[k], geom.contact_frame[k]
            b = GROUND if geom.contact_b[k] < 0 else c.b
            if k in conn_pos:
                w = wrench[conn_pos[k]]
                force, moment = frame.T @ w[:3] * F, frame.T @ w[3:] * M
                util = float(m.connected_utilisation(w[None])[0])
                out.append(
                    ContactForce(c.a, b, "connected", p, frame[0], force, moment,
                                 float(w[0] * F), float(max(-w[0], 0.0) * F), util,
                                 np.zeros((0, 3)), np.zeros((0, 3)))
                )  # fmt: skip
                continue
            sel = np.flatnonzero(v_contact == k)
            pts, fs = geom.vertex_point[verts[sel]], vf[sel]
            force = fs.sum(axis=0)
            moment = np.cross(pts - p, fs).sum(axis=0)
            out.append(
                ContactForce(c.a, b, "dry", p, frame[0], force, moment, float(force @ frame[0]),
                             float(sol.tension[sel].sum() * F), 0.0, pts, fs)
            )  # fmt: skip
        return tuple(out)
