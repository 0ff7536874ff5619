"""P_stab on the real wall: ψ_neighbors ranks, the equilibrium is the necessary condition."""

from __future__ import annotations

import functools

from helpers import SHARED_DESIGNS

from planner import Design, load_design
from planner.bounds.base import BoundStatus
from planner.bounds.stab import UNSUPPORTED_PENALTY, StabProblem, shoring, stab_bound
from planner.config import StabConfig
from planner.deadline import Deadline
from planner.stability import StaticsModel


@functools.cache
def _wall() -> tuple[Design, StaticsModel]:
    design = load_design(SHARED_DESIGNS / "wall_52")
    return design, StaticsModel.build(design)


def _verdict(placed: set[str], order: tuple[str, ...], **cfg: object):  # type: ignore[no-untyped-def]
    design, model = _wall()
    problem = StabProblem(design, frozenset(placed), order, frozenset(), model)
    return stab_bound(problem, StabConfig(**cfg), Deadline.never())  # type: ignore[arg-type]


def test_a_block_on_one_block_of_the_course_below_is_ranked_last() -> None:
    # Block 11 rests on 0 and 1 in running bond; with only 0 placed it tips over.
    tipping = _verdict({"0", "10"}, ("11",))
    standing = _verdict({"0", "10"}, ("1",))
    assert tipping.feasible and tipping.stable == (False,) and tipping.needs_support
    assert standing.stable == (True,) and not standing.needs_support
    assert tipping.score > standing.score + UNSUPPORTED_PENALTY / 2


def test_without_support_the_tipping_order_is_infeasible() -> None:
    v = _verdict({"0", "10"}, ("11",), allow_support=False)
    assert v.status is BoundStatus.INFEASIBLE and "'11'" in v.reason


def test_a_floating_element_is_rejected_before_any_solver() -> None:
    v = _verdict(set(), ("51",))
    assert v.status is BoundStatus.INFEASIBLE and "touch nothing" in v.reason and "'51'" in v.reason


def test_neighbors_scores_follow_the_paper() -> None:
    v = _verdict({"0", "1"}, ("11",), check_statics=False)
    assert v.psi == (-2.0,) and v.stable == (None,)


def test_shoring_names_the_tipping_block() -> None:
    _, model = _wall()
    parts, note = shoring(model, {"0", "10", "11"}, set(), "11")
    assert "11" in parts and note.startswith("temporary support needed") and "kN" in note
