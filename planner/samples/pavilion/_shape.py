"""The pavilion's mid-surface: a dome on a few feet, with an arched opening cut between them.

The surface is one smooth elliptic paraboloid Z = H (1 − (x/a)² − (y/b)²), the simplest
funicular-like dome. Its ground contour Z = 0 is cut by one bay per opening (in plan), from
one foot's end (a springing) to the next foot's, reaching in to distance d from the apex at
its crown: the shell is the part of the dome inside the ground contour and outside the bays,
so its rim rests on the ground along the feet and rises as an arch over each opening, and
the shell itself has no crease. It is parametrised on the unit disk u = ρ (cos θ, sin θ):
plan = S (u r(θ)) + o, with r(θ) the outline's radius in the dome's normalised frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Exponent of the bays' polar profile r = 1 − (1 − d)(1 − s²)^k: below 1 the bay leaves
#: the ground contour steeply, so each opening springs from its feet as an arch.
BAY_EXPONENT = 0.5


@dataclass(frozen=True)
class ShellShape:
    """The mid-surface (lengths in metres, angles in radians, θ in the normalised frame).

    Attributes:
        feet: number of feet (support regions), centred at θ = 2πk / feet.
        height: apex height H.
        foot_angle: half the angle φ each foot covers on the ground contour.
        crown: distance d (normalised, < 1) of each opening's crown from the apex.
        scale: (2,) the dome's semi-axes a, b: plan = scale · normalised.
        offset: (2,) plan position of the apex.
    """

    feet: int
    height: float
    foot_angle: float
    crown: float
    scale: Array
    offset: Array

    @property
    def ground(self) -> Array:
        """(feet, 2) start and end angle θ of each foot's ground arc."""
        c = 2 * np.pi * np.arange(self.feet) / self.feet
        return np.column_stack([c - self.foot_angle, c + self.foot_angle])

    @property
    def crown_height(self) -> float:
        """Height of the openings' crowns (m)."""
        return float(self.height * (1.0 - self.crown**2))

    def radius(self, theta: Array) -> Array:
        """Outline radius r(θ) in the normalised frame: 1 on the feet, the bays elsewhere."""
        theta = np.asarray(theta, dtype=float)
        r = np.ones(theta.shape)
        alpha = np.pi / self.feet - self.foot_angle
        for k in range(self.feet):
            axis = 2 * np.pi * (k + 0.5) / self.feet
            s = (np.mod(theta - axis + np.pi, 2 * np.pi) - np.pi) / alpha
            bay = 1.0 - (1.0 - self.crown) * np.maximum(1.0 - s * s, 0.0) ** BAY_EXPONENT
            r = np.minimum(r, bay)
        return r

    def plan(self, u: Array) -> Array:
        """(n, 2) plan points of parameter points u (n, 2) in the unit disk."""
        theta = np.arctan2(u[:, 1], u[:, 0])
        return u * self.radius(theta)[:, None] * self.scale + self.offset

    def to_param(self, xy: Array) -> Array:
        """(n, 2) parameter points of plan points xy (n, 2): the inverse of :meth:`plan`."""
        w = (xy - self.offset) / self.scale
        return w / self.radius(np.arctan2(w[:, 1], w[:, 0]))[:, None]

    def rho(self, xy: Array) -> Array:
        """(n,) parameter radius of plan points: below 1 inside the outline."""
        return np.linalg.norm(self.to_param(xy), axis=1)

    @property
    def half_extent(self) -> Array:
        """(2,) half the plan's extent along x and y."""
        return 0.5 * np.ptp(self.rim_plan(4096), axis=0)

    def rim_plan(self, samples: int) -> Array:
        """(samples, 2) plan points along the outline."""
        theta = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
        return self.plan(np.column_stack([np.cos(theta), np.sin(theta)]))

    def height_at(self, xy: Array) -> Array:
        """(n,) dome height Z at plan points."""
        w = (xy - self.offset) / self.scale
        return self.height * (1.0 - np.einsum("ij,ij->i", w, w))

    def lift(self, u: Array, grounded: NDArray[np.bool_] | None = None) -> Array:
        """(n, 3) mid-surface points of parameter points u (n, 2); ``grounded`` at z = 0."""
        xy = self.plan(u)
        z = self.height_at(xy)
        if grounded is not None:
            z = np.where(grounded, 0.0, z)
        return np.column_stack([xy, z])

    def normals_at(self, xy: Array) -> Array:
        """(n, 3) upward unit normals of the dome at plan points."""
        grad = -2.0 * self.height * (xy - self.offset) / self.scale**2
        n = np.column_stack([-grad, np.ones(len(xy))])
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def area_density(self, xy: Array) -> Array:
        """Surface area per plan area at plan points: the relaxation's weight."""
        return 1.0 / self.normals_at(xy)[:, 2]

    def area(self, rings: int = 40, sectors: int = 480) -> float:
        """Mid-surface area (m²), from a fine polar triangulation."""
        rho = np.linspace(0.0, 1.0, rings + 1)
        theta = np.linspace(0.0, 2 * np.pi, sectors, endpoint=False)
        R, T = np.meshgrid(rho, theta, indexing="ij")
        u = np.column_stack([(R * np.cos(T)).ravel(), (R * np.sin(T)).ravel()])
        P = self.lift(u).reshape(rings + 1, sectors, 3)
        Q = np.roll(P, -1, axis=1)
        t1 = np.cross(P[1:] - P[:-1], Q[1:] - P[:-1])
        t2 = np.cross(Q[1:] - P[:-1], Q[:-1] - P[:-1])
        return float(0.5 * (np.linalg.norm(t1, axis=-1) + np.linalg.norm(t2, axis=-1)).sum())

    def rim_length(self, t0: float, t1: float, samples: int = 17) -> float:
        """Plan length of the outline between angles t0 < t1."""
        t = np.linspace(t0, t1, samples)
        xy = self.plan(np.column_stack([np.cos(t), np.sin(t)]))
        return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())


def make_shape(
    *, feet: int, span: float, across: float, height: float, foot_length: float, crown: float
) -> ShellShape:
    """The shell whose plan fills a ``span`` × ``across`` box (x × y, centred on the origin).

    The semi-axes follow from the box; the feet's angle is iterated until each foot's
    ground line is ``foot_length`` long.
    """
    foot_angle = min(foot_length / (span + across), 0.8 * np.pi / feet)
    shape = ShellShape(feet, height, foot_angle, crown, np.ones(2), np.zeros(2))
    for _ in range(5):
        rim = ShellShape(feet, height, foot_angle, crown, np.ones(2), np.zeros(2)).rim_plan(4096)
        lo, hi = rim.min(axis=0), rim.max(axis=0)
        scale = np.array([span, across]) / (hi - lo)
        shape = ShellShape(feet, height, foot_angle, crown, scale, -(lo + hi) / 2 * scale)
        now = shape.rim_length(-foot_angle, foot_angle, 65)
        foot_angle = min(foot_angle * foot_length / now, 0.8 * np.pi / feet)
    return shape
