"""Joint speed and acceleration limits of a robot file, with the defaults of each joint type.

A joint of ``montage.robots/1`` may give ``velocity`` (m/s or rad/s), ``acceleration`` (m/s² or
rad/s²) and ``power`` (W, for a hoist or lift whose speed drops with the load). A joint without
``velocity`` or ``acceleration`` gets the default of its type (:data:`DEFAULTS`); each such
default is said in words in the fleet's ``assumed`` list, which a plan embeds.

The defaults are deliberately at the slow end of the machines the default fleet models (see the
figures and their sources in ``default_fleet.yaml``): an unknown machine is timed as a slow one,
so a construction-time estimate errs long rather than short.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.robots.schema import RobotSpec

Array = NDArray[np.float64]

#: m/s², the gravity that a hoist's power lifts against.
GRAVITY = 9.81

#: Per joint type: (velocity, acceleration) for joints the robot file gives none for. A
#: prismatic joint at 0.5 m/s and 0.3 m/s² is slower than a tower crane's trolley (1 m/s) and a
#: mobile base (1 m/s), and as slow as a loaded hoist; a revolute joint at 0.3 rad/s and
#: 0.3 rad/s² is a third of a heavy-payload industrial arm's axis speed (KUKA KR 240 R2900:
#: about 1.7 rad/s at axes 2–3).
DEFAULTS: dict[str, tuple[float, float]] = {
    "prismatic": (0.5, 0.3),
    "revolute": (0.3, 0.3),
}


@dataclass(frozen=True)
class JointLimits:
    """The speed limits of one robot's joints.

    Attributes:
        velocity: (n_dof,) largest speed of each joint (m/s or rad/s).
        acceleration: (n_dof,) largest acceleration (m/s² or rad/s²).
        power: (n_dof,) lifting power (W); ``inf`` where the load does not slow the joint.
        assumed: words for each limit taken from :data:`DEFAULTS`.
    """

    velocity: Array
    acceleration: Array
    power: Array
    assumed: tuple[str, ...]

    def velocity_carrying(self, mass: float) -> Array:
        """(n_dof,) speed limits while carrying ``mass`` kg: a joint with a lifting power moves
        no faster than power / (m g), since its motor cannot lift the load faster."""
        if mass <= 0:
            return self.velocity.copy()
        return np.minimum(self.velocity, self.power / (mass * GRAVITY))


def joint_limits(spec: RobotSpec) -> JointLimits:
    """The limits of a robot file's joints, defaults filled in for those it does not give."""
    velocity, acceleration, power, assumed = [], [], [], []
    for j in spec.joints:
        v_default, a_default = DEFAULTS[j.type]
        unit = "m/s" if j.type == "prismatic" else "rad/s"
        if j.velocity is None:
            assumed.append(
                f"{spec.name}.{j.name}: velocity {v_default} {unit} (the default of a "
                f"{j.type} joint; the robot file gives none)"
            )
        if j.acceleration is None:
            assumed.append(
                f"{spec.name}.{j.name}: acceleration {a_default} {unit}² (the default of a "
                f"{j.type} joint; the robot file gives none)"
            )
        velocity.append(v_default if j.velocity is None else j.velocity)
        acceleration.append(a_default if j.acceleration is None else j.acceleration)
        power.append(np.inf if j.power is None else j.power)
    return JointLimits(
        np.array(velocity, dtype=float),
        np.array(acceleration, dtype=float),
        np.array(power, dtype=float),
        tuple(assumed),
    )
