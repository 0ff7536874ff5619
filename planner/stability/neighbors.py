"""ψ_neighbors and the no-contact test of the stability bound (paper §V-D.3).

ψ_neighbors = -1/|W| Σ_{w ∈ W} |N(w) ∩ U|: minus the average number of already placed
neighbours of the candidate parts W, N(w) being w's neighbours in the contact graph and U the
placed set. The paper uses it with a threshold as a necessary condition "to avoid attempting to
place free floating pieces"; the test that needs no solver is :func:`floating_candidates`.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

from planner.design import Design


def psi_neighbors(design: Design, placed: Collection[str], candidates: Sequence[str]) -> float:
    """ψ_neighbors of candidates W given placed parts U (0.0 when W is empty).

    Only neighbours in U count, as in the paper: a candidate that rests on another candidate
    of the same sequence gets no credit for it.
    """
    if not candidates:
        return 0.0
    placed_set = set(placed)
    nb = design.neighbors
    return -sum(len(placed_set.intersection(nb[w])) for w in candidates) / len(candidates)


def floating_candidates(
    design: Design, placed: Collection[str], candidates: Sequence[str]
) -> tuple[str, ...]:
    """Candidates that, when placed in order, touch nothing that could hold them.

    A candidate is held by something when it is a support (marked, or on the ground), or
    touches the ground, a placed part, or a candidate placed before it in the sequence.
    """
    grounded = {c.a for c in design.ground_contacts}
    nb = design.neighbors
    present = set(placed)
    out = []
    for w in candidates:
        e = design.element(w)
        if not (e.support or w in grounded or present.intersection(nb[w])):
            out.append(w)
        present.add(w)
    return tuple(out)
