"""Diagnoses for people: the sentence, the solver's detail, what to change; grouped by cause."""

from __future__ import annotations

import json
from pathlib import Path

from helpers import box, obj_bytes

from planner import load_design
from planner.bounds.base import BoundFailure
from planner.config import HorizonConfig, PlannerConfig
from planner.diagnosis import diagnose, diagnose_bound, group
from planner.horizon import run_horizon
from planner.outcome import plan_outcome
from planner.plan import Failure
from tests.planner.conftest import write_frame

CONFIG = PlannerConfig(horizon=HorizonConfig(paths=False, t_subgoal=15.0))

#: Reasons P_seq gave for parts of ../shared/designs/crossvault_184 planned without motions
#: (`montage plan … --no-paths`): the rows differ, the parts share a cause.
VAULT = {
    "31": "P_seq: placing element '31': no solution within t_max = 5 s (117 attempts); last "
    "attempt: the NLP found no feasible point (IPOPT Infeasible_Problem_Detected; rows "
    "touch/pick/0 violated by 0.0129)",
    "53": "P_seq: placing element '53': no solution within t_max = 5 s (117 attempts); last "
    "attempt: the NLP found no feasible point (IPOPT Infeasible_Problem_Detected; rows "
    "touch/pick/0 violated by 0.0131)",
    "3": "P_seq: placing element '3': the deadline passed (103 attempts); last attempt: the NLP "
    "found no feasible point (IPOPT Infeasible_Problem_Detected; rows hang/0 violated by 0.408)",
    "v-09": "P_seq: placing element 'v-09': no solution within t_max = 5 s (40 attempts); last "
    "attempt: the NLP found no feasible point (IPOPT Infeasible_Problem_Detected; rows "
    "clear_element/1/0 violated by 0.176)",
}


def test_a_part_whose_place_is_fenced_off_says_so_and_what_to_change(tmp_path: Path) -> None:
    plan = run_horizon(load_design(write_frame(tmp_path, fenced=True)), CONFIG)
    assert plan_outcome(plan).words == "partial — 2 of 3 placed"
    (d,) = [diagnose(f) for f in plan.summary.failures]
    assert d.element == "lintel" and d.cause == "occupied"
    assert (
        d.words == "lintel was not placed: the place of lintel lies in the keep-out zone scaffold."
    )
    assert "keep-out" in d.remedy and d.detail.startswith("P_pose: the target of element")
    # The plan's failure objects carry the diagnosis, additively.
    (f,) = json.loads(plan.to_json())["summary"]["failures"]
    assert f["reason"] == d.detail and f["diagnosis"]["words"] == d.words


def test_parts_resting_on_a_part_not_placed_name_it(tmp_path: Path) -> None:
    """A fence round the whole tower: the bottom block cannot be placed, the top one then has
    nothing to stand on."""
    (tmp_path / "meshes").mkdir()
    meshes = {"a": box((0.6, 0.4, 0.3), (0, 0, 0.15)), "b": box((0.6, 0.4, 0.3), (0, 0, 0.45))}
    for k, m in meshes.items():
        (tmp_path / "meshes" / f"{k}.obj").write_bytes(obj_bytes(m))
    doc = {
        "name": "boxed",
        "site": {
            "ground_z": 0,
            "keep_out": [{"name": "fence", "min": [-1, -1, 0], "max": [1, 1, 3]}],
        },
        "elements": [{"id": k, "mesh": f"meshes/{k}.obj"} for k in meshes],
    }
    (tmp_path / "design.json").write_text(json.dumps(doc))
    plan = run_horizon(load_design(tmp_path), CONFIG)
    assert plan_outcome(plan).kind == "failed"
    found = {f.element: diagnose(f) for f in plan.summary.failures}
    assert found["a"].cause in ("occupied", "reach", "collide", "grasp", "hold")
    assert "fence" in found["a"].words or "reach" in found["a"].words
    assert (
        found["b"].words == "b was not placed: no stable position found for b while a are unplaced."
    )
    assert "temporary support" in found["b"].remedy
    assert all(d.remedy and d.detail for d in found.values())


def test_the_vaults_parts_failing_alike_are_said_once() -> None:
    found = [diagnose(Failure(element=e, bound="seq", reason=r)) for e, r in VAULT.items()]
    assert found[0].words == (
        "31 was not placed: the crane's hook cannot take 31 by one of its faces at its pick."
    )
    assert found[3].words == (
        "v-09 was not placed: the robots cannot hold v-09 at its pick without a link of a robot "
        "passing through it."
    )
    assert all(d.cause == "grasp" and "IPOPT" in d.detail for d in found)
    assert all("IPOPT" not in d.words and "rows" not in d.words for d in found)
    groups = group(found)
    assert [g.elements for g in groups] == [("31", "53"), ("3",), ("v-09",)]
    assert "hangs level" in found[2].words and found[2].cause == "grasp"
    assert groups[0].words == (
        "2 parts (31, 53) were not placed: the crane's hook cannot take the part by one of its "
        "faces at its pick."
    )


def test_a_budget_that_ended_the_last_attempt_asks_for_time() -> None:
    reason = (
        "P_seq: placing element '120': no solution within t_max = 5 s (87 attempts); last "
        "attempt: stopped"
    )
    d = diagnose(Failure(element="120", bound="seq", reason=reason))
    assert d.cause == "time" and "time budget" in d.words and "per subgoal" in d.remedy


def test_a_part_named_like_a_word_is_not_replaced_inside_the_sentence() -> None:
    d = diagnose(Failure(element="a", bound="stab", reason="no order stands"))
    assert d.because == "no order was found in which the part stands"
    assert d.words == "a was not placed: no order was found in which a stands."


def test_a_bounds_own_failure_data_reads_the_same() -> None:
    data = BoundFailure(
        element="v-09",
        waypoint=1,
        nlp_status="Infeasible_Problem_Detected",
        violation=0.176,
        constraint="clear_element/1/0",
    )
    d = diagnose_bound("seq", data)
    assert d.words == diagnose(Failure(element="v-09", bound="seq", reason=VAULT["v-09"])).words
    assert "clear_element/1/0 violated by 0.176" in d.detail
