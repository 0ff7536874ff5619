"""The KOMO-style NLPs of §III-B: P_pose, P_seq and P_full's phase NLPs are built with it."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class NlpConfig:
    """The KOMO-style NLPs of §III-B (:mod:`planner.nlp`)."""

    smooth_k: float = 40.0
    """Sharpness (1/m) of the log-sum-exp smooth maximum over face planes in the collision
    constraints; its bias (≤ ln(n_faces)/k) is subtracted, so the smooth value never
    overestimates the plane distance."""

    margin: float = 0.02
    """Clearance (m) the NLP keeps between robots, held elements and obstacles on top of
    nothing: it absorbs the solver's tolerance so the exact coal check passes."""

    obstacle_slots: int = 10
    """(Capsule, obstacle) pairs per waypoint and agent kept apart: the nearest pairs of the
    guess, plus any coal finds colliding; fixed so one compiled NLP serves every element."""

    element_slots: int = 3
    """Obstacles each carried element is kept clear of (separating planes), per waypoint."""

    robot_pairs: int = 3
    """(Crane capsule, mobile robot capsule) pairs per waypoint kept apart."""

    element_capsules: int = 4
    """Robot capsules per waypoint kept clear of each element that is held or being placed."""

    lean_obstacle_slots: int = 3
    """The bounds solve first with this many (capsule, obstacle) slots per waypoint and agent
    and ``lean_element_slots`` per carried element (a smaller NLP: fewer rows for IPOPT to
    carry), and again with the full counts above once coal finds a collision with a pair
    the lean NLP did not carry. 0 in either: always the full counts. Over the pavilion in
    build order (``bench/bounds.py``), lean first against the full counts always, one after the
    other: P_seq 71 against 148 ms median, the same 375 parts feasible (the lean NLP has 292
    rows where the full one has 443; 256 without its self rows, ``lean_self_rows``)."""

    lean_element_slots: int = 2
    """See ``lean_obstacle_slots``. One slot grew to the full NLP in 147 of the pavilion's 376
    P_seq solves in a plan's order (the carried element met a second obstacle), two in 42,
    and the median was no higher."""

    lean_robot_pairs: int = 1
    """(Crane capsule, mobile robot capsule) pairs of the lean NLP (``lean_obstacle_slots``)."""

    lean_self_rows: bool = False
    """Keep each robot's self-collision rows in the lean NLP (``lean_obstacle_slots``). Left
    out, a lean solution in which a robot meets itself grows to the full NLP, which has them:
    over the pavilion, side by side, 8 % less CPU, the same iterations and parts feasible."""

    lean_element_capsules: int = 1
    """Robot capsules kept clear of each element in the lean NLP (``lean_obstacle_slots``)."""

    prefilter_radius: float = 1.0
    """A pair enters a slot when its two parts are within this distance (m) in the initial
    guess; coal re-checks everything on the solution and adds the pairs that collide before
    solving again."""

    max_faces: int = 16
    """Face planes kept per obstacle and per carried element (the hull's largest faces)."""

    slot_faces: int = 0
    """Face planes of the obstacle kept in each (capsule, obstacle) slot: the ones the capsule
    is farthest in front of in the guess (0: all ``max_faces``). Fewer planes give a smaller
    lower bound on the distance — never a larger one — so the rows stay conservative."""

    max_vertices: int = 24
    """Hull vertices kept per obstacle and per carried element."""

    lift_clearance: float = 0.3
    """postLift (Table I): the lifted element's lowest point is this far above the stock floor."""

    lift_radius: float = 0.5
    """postLift: the lifted element's origin is at most this far (horizontally, m) from where
    it was picked: it is lifted above the stock area, not carried off yet."""

    handover_clearance: float = 0.3
    """preHandover: every vertex of the element is this far (m) above where it ends at its
    target, so the placement is a descent from above."""

    handover_radius: float = 0.5
    """preHandover: the element's origin is at most this far (horizontally) from its target's."""

    touch_inset: float = 0.03
    """The mobile robot's touch puts its tool-centre point on a face at least this far (m)
    inside its edges (half the face's inradius on narrower faces). The crane's touch has
    none: it hangs the element at its centre of mass."""

    touch_min_width: float = 0.04
    """Faces with a smaller inradius (m) are not offered for a touch: slivers and edges."""

    approach_angle_mobile: float = 0.15
    """The mobile robot's grasp by touch pushes along its tool's approach axis, at most this
    angle (rad) from the face's inward normal: a gripper tip tilted by θ sinks r(1 - cos θ)
    into the face, 0.6 mm at 0.15 rad for the 5 cm default tip, within the scene's tolerance
    once the element is placed and the tip still rests on it."""

    approach_angle_crane: float = 1.2
    """The same for the crane's hook (rad): it hangs plumb, so it takes elements on any face
    that looks up, tilted elements included."""

    touch_tolerance: float = 2.5e-3
    """The exact check accepts a touch when the tool-centre point is this close (m) to the
    element's mesh (the replay, ``planner.verify``, allows 3 mm). A face merged from a faceted
    surface lies up to 5 mm outside it: where the tool lands that far above the mesh (a
    dished surface), the NLP is solved again with the tool on another face."""

    fit_tolerance: float = 1e-4
    """The exact check accepts fitPose when position (m) and angle (rad) errors are below this."""

    collision_curvature: bool = False
    """Give IPOPT the curvature of the robots' clearance rows (capsules against obstacles,
    elements and each other) in the Hessian of the Lagrangian. Left out (False), it is exact
    where those inequalities are inactive and a Gauss–Newton linearisation where they bind, and
    the Hessian costs 22k instructions instead of 748k (P_seq; P_pose 478 instead of 222k). Side
    by side on the pavilion's first 60 parts (``bench/seq_options.py``): P_seq 77 against 129 ms
    median, 24 against 27 iterations, all 60 feasible either way."""

    separation_curvature: bool = True
    """Give IPOPT the curvature of the carried elements' separating-plane rows (plane normal
    times vertex, bilinear: an indefinite Hessian block). Left out, P_seq took 4 % less CPU
    over the pavilion's first 40 parts (22 against 24 iterations, ``bench/seq_options.py``):
    within the noise, so kept."""

    separation_weight: float = 10.0
    """Weight of a pull of each separating plane (carried element against an obstacle) to
    its guess, ``w · |plane − guess|²``: the planes are free variables with no cost of their
    own, and without it IPOPT moved them far along directions their rows leave flat (an
    offset from 2.2 to 7.3 m within one solve), iterations that bought nothing. Side by side
    over the pavilion's first 120 parts (``bench/seq_options.py``): P_seq CPU −13 % with
    weight 1, −17 % with 10 against none. 0 leaves it out."""

    path_weight: float = 1.0
    """Weight of f_path, the squared joint steps between consecutive switching configurations."""

    ipopt_max_iter: int = 150
    """IPOPT's iteration limit per solve."""

    compile_dir: str | None = None
    """Directory where the NLPs are compiled to machine code (C, by the system's compiler)
    and cached by the hash of their code (:meth:`planner.nlp.komo.KomoBuilder.build`); None
    runs them in CasADi's virtual machine. It serves P_pose, P_seq and P_full's phase NLPs of
    :attr:`FullConfig.steps` waypoints alike; the rarely needed smoothing NLPs
    (:attr:`FullConfig.smooth_steps`) always run in the virtual machine, since compiling takes
    minutes per NLP shape (once per machine)."""

    ipopt_print_level: int = 0
    """IPOPT's print level (0: silent; 5: one line per iteration, for debugging)."""

    ipopt_mu_init: float = 0.01
    """IPOPT's initial barrier parameter: small, because the guesses start near feasibility."""

    ipopt_max_cpu_time: float = 1.0
    """IPOPT stops a single solve after this many seconds of CPU: a solve that long is lost."""

    ipopt_max_wall_time: float = 3.0
    """... and after this many seconds on the wall clock: a deadline or cancel token is
    honoured between solves, so this bounds how late a bound notices it on a busy machine."""

    ipopt_constr_mult_init_max: float = 0.0
    """IPOPT's ``constr_mult_init_max`` for P_seq's NLP: the constraints' first multipliers
    are IPOPT's least-squares estimate unless it exceeds this, else zero. Zero always: the
    guesses start near feasibility, and the estimate's pull sent the first steps away from it
    (side by side over the pavilion's first 160 parts, ``bench/seq_options.py``: P_seq −15 %
    CPU, 16 against 18 iterations). P_pose keeps IPOPT's default, 1000: zero there cost it
    +17 % CPU over the first 150 parts (``bench/seq_options.py --bound pose``)."""

    ipopt_tol: float = 1e-3
    """IPOPT's convergence tolerance on the scaled optimality error (the cost's optimality
    matters less to a bound than its feasibility)."""

    ipopt_constr_viol_tol: float = 1e-6
    """IPOPT's constraint-violation tolerance (m, rad): what the exact checks build on."""

    solver_options: tuple[tuple[str, str | float | int | bool], ...] = ()
    """CasADi's own options of the solver (``nlpsol``'s, not IPOPT's) as (name, value) pairs,
    e.g. (("calc_lam_p", False),): what ``bench/seq_options.py`` compares side by side."""

    ipopt_options: tuple[tuple[str, str | float | int], ...] = ()
    """Further IPOPT options as (name, value) pairs, applied last (over the ones above):
    what ``bench/seq_options.py`` compares side by side."""
