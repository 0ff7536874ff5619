"""The review panel's words."""

from __future__ import annotations

from frontend_helpers import make_step

from frontend import _text as T
from frontend._live import LiveStatus


def test_position_says_how_many_parts_stand() -> None:
    assert T.position_text(3, 0.0, 15).startswith("**Placed 3 / 15**")
    assert "step 4 next" in T.position_text(3, 0.0, 15)
    assert "step 4 in progress (50 %)" in T.position_text(3, 0.5, 15)
    assert "all steps done" in T.position_text(15, 0.0, 15)
    assert "of 40 parts" in T.position_text(3, 0.0, 31, total=40)
    assert "no steps" in T.position_text(0, 0.0, 0)


def test_a_step_tells_actions_timings_and_support() -> None:
    text = T.step_text(make_step(0, "v-03", needs_support=True), "A")
    assert "**A: step 1** · element `v-03`" in text
    assert "pick (crane, 0.0–2.0 s) → liftUp" in text
    assert "needs support" in text and "hold it at its left end" in text
    assert "P_stab 2 ms feasible" in text and "P_seq 400 ms feasible (2 restarts)" in text
    assert "does not stand" in text


def test_a_click_on_an_unplanned_part_says_why() -> None:
    assert "`top`** · not placed  \nno grasp" in T.element_text("top", None, 0, "no grasp")
    assert "not in the plan yet" in T.element_text("top", None, 0)
    assert "(placed)" in T.element_text("a", make_step(0, "a"), 1)
    assert "not placed yet" in T.element_text("a", make_step(2, "a"), 1)


def test_live_text_shows_n_h_and_candidates() -> None:
    live = LiveStatus(status="running", placed=4, total=10, subgoal=4, n_h=2, estimate_left=90)
    text = T.live_text(live, candidates=3)
    assert "4 / 10 parts placed" in text and "current n_h = 2" in text
    assert "about 1 min 30 s left" in text
    assert "one of 3 candidate parts" in text
    assert T.seconds_text(0.25) == "250 ms" and T.seconds_text(7300) == "2 h 01 min"


def test_a_failure_reads_in_words_with_what_to_change_and_the_detail_last() -> None:
    reason = (
        "P_seq: placing element 'v-09': no solution within t_max = 5 s (40 attempts); last "
        "attempt: the NLP found no feasible point (IPOPT Infeasible_Problem_Detected; rows "
        "clear_element/1/0 violated by 0.176)"
    )
    text = T.failure_text({"element": "v-09", "bound": "seq", "reason": reason})
    words, change, detail = text.split("  \n")
    assert words.startswith("v-09 was not placed: the robots cannot hold v-09 at its pick")
    assert change.startswith("**What you can change:**") and "IPOPT" not in words + change
    assert "clear\\_element/1/0 violated by 0.176" in detail  # escaped: planner text is untrusted
    # A finished job's panel says its outcome, never its state.
    live = LiveStatus(
        status="succeeded", placed=156, total=184, outcome="partial — 156 of 184 placed"
    )
    assert T.live_text(live).startswith("**partial — 156 of 184 placed**")
