"""ψ_statics: the static equilibrium of a partial structure U ∪ W (paper §IV-C, §V-D.3).

:class:`StaticsModel` assembles once per design the equilibrium matrix of the *whole* structure
(:mod:`planner.stability.equilibrium`): dry vertex forces in friction cones with penalised
tension columns (:mod:`planner.stability.rbe`), connected joint wrenches within capacities
(:mod:`planner.stability.connected`), gravity, reactions of fixed parts and external supports.
A partial state only switches columns on and off: the LP gets the state's rows and active
columns (PIQP), or is one persistent HiGHS instance that hot-starts from the previous state's
basis; a connected state is one sparse factorisation of a stiffness matrix assembled from
per-design blocks (elastic.py).

ψ of a state with dry contacts is the tension ratio (rbe.py); ψ of a state whose active contacts
are all connected is the paper's torque measure, Σ |joint moment| / |U ∪ W| (connected.py).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.csgraph import connected_components

from planner.config import StabilityConfig
from planner.deadline import Deadline
from planner.design import Design
from planner.stability import connected as conn_mod
from planner.stability.elastic import ElasticSystem
from planner.stability.equilibrium import (
    Array,
    gravity_block,
    reaction_block,
    slack_block,
    support_block,
)
from planner.stability.evaluate import evaluate_state
from planner.stability.interfaces import StaticsGeometry, statics_geometry
from planner.stability.lp import HighsLP, LPSolution, PiqpLP
from planner.stability.neighbors import floating_candidates
from planner.stability.rbe import dry_blocks
from planner.stability.results import StabilityResult, SupportResult, UnknownElementError
from planner.stability.solution import ForceBuilder, Mode, StateSolution
from planner.stability.support import needed_support

logger = logging.getLogger(__name__)

Bool = NDArray[np.bool_]

#: A joint within this relative excess of its capacity is within it (solver round-off).
CAPACITY_SLACK = 1e-9
BLOCKS = ("dry", "tension", "connected", "gravity", "reaction", "slack", "support")


@dataclass(frozen=True, eq=False)
class State:
    """A partial structure as masks over the design's elements (n) and contacts (m).

    Attributes:
        parts: ids of U ∪ W, sorted.
        present: (n,) placed or candidate.
        fixed: (n,) present and held fixed (a support, or held by a robot or a shore).
        free: (n,) present and not fixed: these parts need equilibrium.
        active: (m,) contacts whose ends are both present and one of them free.
    """

    parts: tuple[str, ...]
    present: Bool
    fixed: Bool
    free: Bool
    active: Bool


class StaticsModel:
    """The statics of one design: build once (:meth:`build`), evaluate many partial states.

    Not thread-safe (with ``lp_solver="highs"`` it keeps HiGHS instances whose basis carries
    over between calls): use one model per worker. Verdicts and ψ never depend on the order of
    calls; with HiGHS the reported forces may be another optimal solution of the same LP.
    """

    def __init__(self, design: Design, config: StabilityConfig) -> None:
        """Assemble the full equilibrium matrix; prefer :meth:`build`."""
        t0 = time.perf_counter()
        self.design = design
        self.config = config
        self.geom: StaticsGeometry = statics_geometry(design)
        geom = self.geom
        self.mu = design.structure.friction if config.friction is None else config.friction
        self.force_unit = config.gravity * geom.mass_scale  # N per scaled force unit
        self.moment_unit = self.force_unit * geom.length_scale  # N·m per scaled moment unit
        contacts = geom.contacts
        is_ground = geom.contact_b < 0
        self.connected: Bool = np.array(
            [c.model == "connected" or (config.joints_as_connected and c.kind == "joint")
             for c in contacts], dtype=bool,
        )  # fmt: skip
        # With fixed supports every grounded element is fixed: its ground contacts carry nothing.
        self.used: Bool = ~is_ground | (not config.fix_supports)
        gen, ten, self.dry_vertices, self.generators = dry_blocks(
            geom, self.used & ~self.connected, self.mu, config.friction_facets
        )
        self.caps = conn_mod.scaled_capacities(geom, config, config.gravity)
        self.connected_contacts = np.flatnonzero(self.used & self.connected)
        conn = conn_mod.connected_block(geom, self.used & self.connected, self.caps)
        blocks = {
            "dry": gen,
            "tension": ten,
            "connected": conn,
            "gravity": gravity_block(geom),
            "reaction": reaction_block(geom),
            "slack": slack_block(geom),
            "support": support_block(geom),
        }
        self.blocks = blocks
        sizes = [blocks[k].size for k in BLOCKS]
        starts = np.concatenate([[0], np.cumsum(sizes)])
        self.slices = {k: slice(int(starts[i]), int(starts[i + 1])) for i, k in enumerate(BLOCKS)}
        self.A = sp.hstack([blocks[k].A for k in BLOCKS], format="csc")
        cat = np.concatenate
        self.col_contact = cat([blocks[k].contact for k in BLOCKS])
        self.lower_on = cat([blocks[k].lower for k in BLOCKS])
        self.upper_on = cat([blocks[k].upper for k in BLOCKS])
        n_col = self.A.shape[1]
        self.lps: dict[str, HighsLP | PiqpLP]
        if config.lp_solver == "highs":
            # One HiGHS instance per objective: switching would spoil each one's warm basis.
            self.lps = {mode: HighsLP(self.A) for mode in ("psi", "locate", "support")}
        else:
            piqp = PiqpLP(self.A, self.slices["gravity"], self.slices["reaction"])
            self.lps = {"psi": piqp, "locate": piqp, "support": piqp}
        self._fallback: HighsLP | None = None
        self.elastic = ElasticSystem(conn, self.caps, geom.n_elements)
        self.gravity_rhs = -np.asarray(blocks["gravity"].A.sum(axis=1)).ravel()
        grounded = np.zeros(geom.n_elements, dtype=bool)
        grounded[geom.contact_a[is_ground]] = True
        if config.fix_supports:
            self.fixed_base = np.array([e.support for e in design.elements], dtype=bool)
        else:
            self.fixed_base = np.array([e.marked_support for e in design.elements]) & ~grounded
        self.build_seconds = time.perf_counter() - t0
        logger.debug(
            "statics of %s: %d rows, %d columns (%s), built in %.3f s",
            design.name, self.A.shape[0], n_col,
            ", ".join(f"{k} {s}" for k, s in zip(BLOCKS, sizes, strict=True)), self.build_seconds,
        )  # fmt: skip

    @classmethod
    def build(cls, design: Design, config: StabilityConfig | None = None) -> StaticsModel:
        """The statics model of a design (geometry cached on the design, matrix built once)."""
        return cls(design, config or StabilityConfig())

    # -- states -----------------------------------------------------------------------------

    def state(self, parts: Collection[str], held: Collection[str] = ()) -> State:
        """Masks of the partial structure made of ``parts``, with ``held`` parts fixed."""
        index = self.design.index
        unknown = tuple(sorted({p for p in (*parts, *held) if p not in index}))
        if unknown:
            raise UnknownElementError(unknown)
        n = self.geom.n_elements
        present = np.zeros(n, dtype=bool)
        present[[index[p] for p in parts]] = True
        fixed = self.fixed_base.copy()
        fixed[[index[p] for p in held]] = True
        fixed &= present
        free = present & ~fixed
        a, b = self.geom.contact_a, self.geom.contact_b
        present_x, free_x = np.append(present, True), np.append(free, False)  # [-1] = ground
        active = self.used & present_x[a] & present_x[b] & (free_x[a] | free_x[b])
        return State(tuple(sorted(parts)), present, fixed, free, active)

    def floating_groups(self, st: State) -> tuple[str, ...]:
        """Present parts in a group of touching parts with no fixed part and no ground contact."""
        n = self.geom.n_elements
        a, b = self.geom.contact_a, self.geom.contact_b
        present_x = np.append(st.present, True)
        edge = present_x[a] & present_x[b] & (self.used | (b >= 0))
        ea, eb = a[edge], np.where(b[edge] < 0, n, b[edge])
        graph = sp.coo_matrix((np.ones(len(ea)), (ea, eb)), shape=(n + 1, n + 1))
        _, label = connected_components(graph, directed=False)
        anchored = np.zeros(label.max() + 1, dtype=bool)
        anchored[label[np.append(st.fixed, True)]] = True
        bad = st.present & ~anchored[label[:n]]
        return tuple(self.geom.ids[i] for i in np.flatnonzero(bad))

    # -- LP ---------------------------------------------------------------------------------

    def solve_lp(
        self, st: State, mode: Mode, time_limit: float, support_weight: Array | None = None
    ) -> StateSolution:
        """Solve the state's LP in one of three modes, each always feasible.

        ``psi``: tension allowed at cost 1, a wrench at each free part's COM at
        ``support_penalty`` (the residual). ``locate``: no tension, that wrench at cost 1: the
        parts it holds are the failing ones. ``support``: no tension, forces at the support
        points of the free parts at ``support_weight`` (n,) per unit (default 1).
        """
        s = self.slices
        on = np.zeros(self.A.shape[1], dtype=bool)
        contacts = slice(s["dry"].start, s["connected"].stop)
        on[contacts] = st.active[self.col_contact[contacts]]
        if mode != "psi":
            on[s["tension"]] = False
        on[s["gravity"]] = st.free
        on[s["reaction"]] = np.repeat(st.fixed, 6)
        cost = np.zeros(self.A.shape[1])
        if mode == "support":
            owner = self.blocks["support"].end_a
            on[s["support"]] = st.free[owner]
            w = np.ones(self.geom.n_elements) if support_weight is None else support_weight
            cost[s["support"]] = w[owner]
        else:
            on[s["slack"]] = np.repeat(st.free, 12)
            cost[s["slack"]] = self.config.support_penalty if mode == "psi" else 1.0
            cost[s["tension"]] = 1.0
        sol: LPSolution = self.lps[mode].solve(
            on, cost, self.lower_on, self.upper_on, st.free, time_limit
        )
        if sol.status == "error" and isinstance(self.lps[mode], PiqpLP):
            # PIQP gave up on the numerics: HiGHS's simplex is slower but does not.
            logger.warning(
                "PIQP failed on a %d-part state (%s); retrying with HiGHS", len(st.parts), mode
            )
            if self._fallback is None:
                self._fallback = HighsLP(self.A)
            sol = self._fallback.solve(on, cost, self.lower_on, self.upper_on, st.free, time_limit)
        return StateSolution.from_lp(self, sol)

    def force_builder(self, st: State, sol: StateSolution) -> ForceBuilder:
        """A callable that lists the contact forces of a solution (built only when asked)."""
        return ForceBuilder(self, st.active.copy(), sol)

    def elastic_solve(self, st: State) -> StateSolution | None:
        """The elastic joint wrenches of an all-connected state (None when singular)."""
        t0 = time.perf_counter()
        active = st.active[self.connected_contacts]
        x = self.elastic.solve(st.free, active, self.gravity_rhs)
        if x is None:
            return None
        return StateSolution.from_connected(self, x, time.perf_counter() - t0)

    def reactions(self, st: State, sol: StateSolution) -> dict[str, Array]:
        """The wrench (6,) each fixed part of the state receives from outside (N; N·m about its
        centre of mass) to stay put under the connected joint forces of ``sol`` and gravity."""
        rows_x = self.blocks["connected"].A @ sol.connected  # wrench on each row, scaled
        out = {}
        for i in np.flatnonzero(st.fixed):
            r = slice(6 * i, 6 * i + 6)
            w = self.gravity_rhs[r] - rows_x[r]
            out[self.geom.ids[i]] = np.concatenate(
                [w[:3] * self.force_unit, w[3:] * self.moment_unit]
            )
        return out

    def overloaded(self, st: State, sol: StateSolution) -> tuple[tuple[str, str], ...]:
        """Active joints whose wrench in ``sol`` exceeds a capacity, as (a, b) ids."""
        active = st.active[self.connected_contacts]
        use = self.connected_utilisation(sol.connected.reshape(-1, 6))
        over = np.flatnonzero(active & (use > 1.0 + CAPACITY_SLACK))
        contacts = [self.geom.contacts[self.connected_contacts[j]] for j in over]
        return tuple((c.a, c.b) for c in contacts)

    def free_ends(self, st: State, pairs: Sequence[tuple[str, str]]) -> tuple[str, ...]:
        """The free parts among the ends of contacts (a, b), sorted."""
        index = self.design.index
        ends = {p for pair in pairs for p in pair if p in index and st.free[index[p]]}
        return tuple(sorted(ends))

    def connected_utilisation(self, wrench: Array) -> Array:
        """(k,) capacity share used by joint wrenches (k, 6) in scaled units."""
        return conn_mod.contact_utilisation(wrench.ravel(), self.caps)

    def time_left(self, deadline: Deadline | None) -> float:
        """Seconds one solve may take: the config's limit, shortened by the deadline (0 once
        it has passed or its token was cancelled)."""
        if deadline is None:
            return self.config.time_limit
        return min(self.config.time_limit, deadline.remaining())

    # -- the public API (evaluate.py, support.py) -------------------------------------------

    def evaluate(
        self,
        placed: Collection[str],
        candidates: Sequence[str] = (),
        *,
        held: Collection[str] = (),
        deadline: Deadline | None = None,
    ) -> StabilityResult:
        """ψ_statics of U ∪ W and the bound's verdict (see :class:`StabilityResult`).

        Args:
            placed: U, the parts already standing.
            candidates: W, the parts a candidate action sequence places, in order.
            held: parts held fixed (by a robot, a shore or falsework) in this state.
            deadline: when to give up (status ``timeout``); None: each solve within the
                config's ``time_limit`` only.
        """
        return evaluate_state(self, placed, candidates, held, deadline)

    def needed_support(
        self,
        placed: Collection[str],
        candidates: Sequence[str] = (),
        *,
        held: Collection[str] = (),
        deadline: Deadline | None = None,
    ) -> SupportResult:
        """The parts that must be held or shored for U ∪ W to stand, and where.

        Parts in ``held`` are already held (by a robot, a shore or falsework): they stay in the
        structure, fixed, and the result names only the parts to hold besides them.
        """
        return needed_support(self, placed, candidates, deadline, held)

    def floating_candidates(
        self, placed: Collection[str], candidates: Sequence[str]
    ) -> tuple[str, ...]:
        """Candidates touching nothing that holds them (no solver; see neighbors.py)."""
        return floating_candidates(self.design, placed, candidates)


__all__ = ["State", "StaticsModel"]
