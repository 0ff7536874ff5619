"""P_full's named constants (paper §III-B, §IV-F): those of the exact check and of the solver,
each with the reason for its value. Its options are :class:`planner.config.FullConfig`.
"""

from __future__ import annotations

#: Beyond this distance (m) from what moves, nothing is looked at by the clearance bound of
#: the exact check: a state that far from everything lets it skip 25 cm of motion at once.
CLEARANCE_HORIZON = 0.5

#: States of a motion the scene checks in one batch (:meth:`planner.bounds.full.check.
#: PathChecker.valid_motion`): a motion that fails early is not checked to its end.
MOTION_CHUNK = 10

#: An iterate whose rows are violated by at most this much (m, or m² for the robot pairs) is
#: judged by the exact check like a converged one: the rows are conservative stand-ins for
#: the geometry, and IPOPT often stops at its time limit a fraction of a millimetre short
#: when an element settles between its neighbours.
NEAR_FEASIBLE = 1e-3

#: A refinement that leaves the exact check finding only pairs it found before, each at least
#: this share of its depth then, stops the phase: the NLP carried them and could not clear
#: them (its rows sample the geometry), so more solves only cost time before P_RRT.
STAGNATION = 0.5
