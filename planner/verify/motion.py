"""One step's motion as dense states: joint values, every body's pose, where the element is.

Both agents follow their sampled joint trajectories linearly between samples. The states
checked are spaced so that no point of any robot shape or of the carried element moves more
than ``max_step`` between two of them: a body's points lie within its reach ``r`` of its
centre, so none moves farther than ``|Δc| + r·θ`` (θ the angle it turns), which the spacing
bounds at every pair of consecutive states.

The element waits at the stock until its first holder takes it, rides rigidly with each
holder's tool (``T_world_tool @ G``, the holding's grasp), and rests where the last holder lets
it go.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.verify.robots import VFleet

Array = NDArray[np.float64]


def quat_matrix(q_wxyz: Sequence[float]) -> Array:
    """(3, 3) rotation of a unit quaternion (w, x, y, z); normalised first."""
    w, x, y, z = np.asarray(q_wxyz, dtype=float) / np.linalg.norm(q_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def angles(Ra: Array, Rb: Array) -> Array:
    """(n,) rotation angle between (n, 3, 3) rotations, rad."""
    tr = np.einsum("nij,nij->n", Ra, Rb)
    out: Array = np.arccos(np.clip((tr - 1) / 2, -1.0, 1.0))
    return out


@dataclass(frozen=True)
class Window:
    """``agent`` holds the element from ``t0`` to ``t1`` with grasp ``G`` (4, 4), ``by``
    touch or hanging from its sling."""

    agent: str
    t0: float
    t1: float
    G: Array
    by: str = "touch"


@dataclass(frozen=True)
class States:
    """Dense states of one step.

    Attributes:
        t: (N,) seconds from the start of the step.
        q: agent → (N, n_dof).
        bodies: agent → (N, n_bodies, 4, 4) body poses.
        T_element: (N, 4, 4) the step's element.
        phase: (N,) 0 at the stock, 1 held, 2 let go.
        holder: agent → (N,) whether it holds the element.
    """

    t: Array
    q: dict[str, Array]
    bodies: dict[str, Array]
    T_element: Array
    phase: NDArray[np.int64]
    holder: dict[str, NDArray[np.bool_]]


class StepMotion:
    """Where everything is at any time of one step."""

    def __init__(
        self,
        fleet: VFleet,
        t: Array,
        q: Mapping[str, Array],
        windows: Sequence[Window],
        centre: Array,
        reach: float,
    ) -> None:
        """``t`` (n,), ``q`` agent → (n, n_dof) samples; ``centre`` (3,) and ``reach`` of the
        element's box in its own frame."""
        self.fleet, self.t, self.q, self.windows = fleet, t, dict(q), list(windows)
        self.centre, self.reach = centre, reach
        ends = [self._tool_at(w, w.t0) for w in self.windows[:1]]
        self.T_stock = ends[0] if ends else np.eye(4)
        last = self.windows[-1] if self.windows else None
        self.T_final = self._tool_at(last, last.t1) if last else np.eye(4)

    def joints(self, t: Array) -> dict[str, Array]:
        """agent → (N, n_dof) joint values at times ``t``, linear between samples."""
        out = {}
        for a, Q in self.q.items():
            out[a] = np.stack([np.interp(t, self.t, Q[:, j]) for j in range(Q.shape[1])], axis=1)
        return out

    def _tool_at(self, w: Window, t: float) -> Array:
        q = self.joints(np.array([t]))[w.agent]
        out: Array = self.fleet.robot(w.agent).tool(q)[0] @ w.G
        return out

    def at(self, t: Array) -> States:
        """The states at times ``t`` (N,)."""
        q = self.joints(t)
        bodies = {r.name: r.bodies(q[r.name]) for r in self.fleet.robots if r.name in q}
        n = len(t)
        T = np.repeat(self.T_stock[None], n, axis=0)
        phase = np.zeros(n, dtype=np.int64)
        holder = {a: np.zeros(n, dtype=bool) for a in q}
        done = np.zeros(n, dtype=bool)
        eps = 1e-9
        if self.windows:
            phase[t > self.windows[-1].t1 + eps] = 2
            T[phase == 2] = self.T_final
            done |= phase == 2
            done |= t < self.windows[0].t0 - eps
        for w in self.windows:
            inside = (t >= w.t0 - eps) & (t <= w.t1 + eps)
            holder[w.agent] |= inside
            mine = inside & ~done
            if mine.any():
                r = self.fleet.robot(w.agent)
                T[mine] = bodies[w.agent][mine, r.tool_body] @ r.T_body_tool @ w.G
                phase[mine] = 1
                done |= mine
        # A gap between windows (reported apart): the element stays where it was let go.
        for k in np.flatnonzero(~done):
            before = [w for w in self.windows if w.t1 < t[k]]
            if before:
                last = max(before, key=lambda w: w.t1)
                T[k] = self._tool_at(last, last.t1)
                phase[k] = 1
        return States(t, q, bodies, T, phase, holder)

    def chords(self, s: States) -> Array:
        """(N - 1,) bound on how far any point of a robot shape or the element moves between
        consecutive states (m)."""
        n = len(s.t)
        out = np.zeros(max(n - 1, 0))
        if n < 2:
            return out
        for r in self.fleet.robots:
            if r.name not in s.bodies:
                continue
            B = s.bodies[r.name]
            for sh in r.shapes:
                if sh.body == 0:
                    continue
                T = B[:, sh.body] @ sh.T_body
                d = np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1)
                d += sh.reach * angles(T[:-1, :3, :3], T[1:, :3, :3])
                np.maximum(out, d, out=out)
        T = s.T_element
        c = T[:, :3, :3] @ self.centre + T[:, :3, 3]
        d = np.linalg.norm(np.diff(c, axis=0), axis=1)
        d += self.reach * angles(T[:-1, :3, :3], T[1:, :3, :3])
        return np.maximum(out, d)

    def dense(self, max_step: float, extra: Sequence[float] = ()) -> States:
        """States spaced so that nothing moves more than ``max_step`` between two of them;
        the samples and the ``extra`` times (grasp instants) included."""
        t = np.unique(np.concatenate([self.t, np.asarray(extra, dtype=float)]))
        s = self.at(t)
        for _ in range(12):
            c = self.chords(s)
            far = c > max_step
            if not far.any():
                return s
            m = np.maximum(1, np.ceil(c / max_step)).astype(int)
            pieces = [t[i] + (t[i + 1] - t[i]) * np.arange(m[i]) / m[i] for i in range(len(t) - 1)]
            t = np.unique(np.concatenate([*pieces, t[-1:]]))
            s = self.at(t)
        return s
