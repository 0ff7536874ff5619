"""The receding-horizon loop end to end on a small design: real P_stab, P_pose and P_seq."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers import box

from planner import Design, load_design
from planner.bounds.base import CancelToken, Deadline
from planner.config import PlannerConfig
from planner.horizon import HorizonConfig, plan_design
from planner.plan import Plan
from planner.search import SearchConfig

HORIZON = HorizonConfig(paths=False, t_subgoal=40.0)


def test_plans_every_element_in_a_standing_order(tower: Design) -> None:
    events: list[dict] = []
    plan = plan_design(tower, PlannerConfig(), SearchConfig(), HORIZON, on_event=events.append)
    assert plan.status == "complete", plan.summary.failures
    order = [s.element for s in plan.steps]
    assert sorted(order) == ["a", "b", "c", "d"]
    assert order.index("a") < order.index("b") < order.index("c")  # never floating
    assert [s.order for s in plan.steps] == [0, 1, 2, 3]
    for s in plan.steps:
        assert [a.action for a in s.actions] == ["pick", "liftUp", "handover", "place"]
        assert {t.agent for t in s.trajectories} == {"crane", "mobile"}
        assert s.duration > 0 and s.psi is not None
    kinds = [e["type"] for e in events]
    assert kinds[0] == "started" and kinds[-1] == "finished"
    assert kinds.count("subgoal_solved") == 4
    assert plan.summary.parts_placed == 4 and plan.summary.construction_seconds > 0
    assert {"stab", "pose", "seq"} <= set(plan.summary.bound_seconds)
    Plan.from_json(plan.to_json())  # the plan is valid montage.plan/1


def test_resume_continues_exactly(tower: Design) -> None:
    full = plan_design(tower, PlannerConfig(), SearchConfig(), HORIZON)
    partial = full.model_copy(update={"steps": full.steps[:2], "status": "partial"})
    partial = partial.model_copy(
        update={"summary": full.summary.model_copy(update={"horizon": full.summary.horizon[:2]})}
    )
    resumed = plan_design(tower, PlannerConfig(), SearchConfig(), HORIZON, resume=partial)
    assert [s.element for s in resumed.steps] == [s.element for s in full.steps]
    for a, b in zip(resumed.steps[2:], full.steps[2:], strict=True):
        assert a.trajectories == b.trajectories  # same seeds, same start: the same solution


def test_cancel_stops_the_run(tower: Design) -> None:
    token = CancelToken()

    def on_event(event: dict) -> None:
        if event["type"] == "subgoal_solved":
            token.cancel()

    plan = plan_design(
        tower,
        PlannerConfig(),
        SearchConfig(),
        HORIZON,
        on_event=on_event,
        deadline=Deadline.never(token),
    )
    assert plan.status == "cancelled" and len(plan.steps) == 1


def test_an_element_out_of_reach_is_diagnosed(tmp_path: Path) -> None:
    import json

    from helpers import obj_bytes

    (tmp_path / "meshes").mkdir()
    meshes = {"a": box((0.6, 0.4, 0.3), (0, 0, 0.15)), "b": box((0.6, 0.4, 0.3), (0, 0, 0.45))}
    for k, m in meshes.items():
        (tmp_path / "meshes" / f"{k}.obj").write_bytes(obj_bytes(m))
    doc = {
        "name": "boxed",
        "site": {
            "ground_z": 0,
            "keep_out": [{"name": "fence", "min": [-1, -1, 0.0], "max": [1, 1, 3]}],
        },
        "elements": [{"id": k, "mesh": f"meshes/{k}.obj"} for k in meshes],
    }
    (tmp_path / "design.json").write_text(json.dumps(doc))
    design = load_design(tmp_path)
    plan = plan_design(
        design, PlannerConfig(), SearchConfig(), HorizonConfig(paths=False, t_subgoal=15)
    )
    assert plan.status == "failed" and not plan.steps
    reasons = {f.element: f for f in plan.summary.failures}
    assert set(reasons) == {"a", "b"}
    assert reasons["a"].bound in ("pose", "seq") and "'a'" in reasons["a"].reason
    assert "could not be placed" in reasons["b"].reason and "a" in reasons["b"].reason


def test_checkpoint_file_resumes_like_the_plan(tower: Design, tmp_path: Path) -> None:
    from planner.checkpoint import CheckpointWriter, partial_plan, read_events

    ckpt = tmp_path / "run.ckpt"
    writer = CheckpointWriter(ckpt, tower.name, tower.content_hash, {})
    full = plan_design(tower, PlannerConfig(), SearchConfig(), HORIZON, on_event=writer)
    lines = ckpt.read_text().splitlines()
    # a crash while writing the third subgoal: keep two, tear the third line
    ckpt.write_text("\n".join(lines[:3]) + "\n" + lines[3][: len(lines[3]) // 2])
    partial = partial_plan(read_events(ckpt))
    assert [s.element for s in partial.steps] == [s.element for s in full.steps[:2]]
    resumed = plan_design(tower, PlannerConfig(), SearchConfig(), HORIZON, resume=partial)

    def same(step: object) -> dict:  # everything but the wall-clock timings
        return step.model_dump(exclude={"timings"})  # type: ignore[attr-defined]

    assert [same(s) for s in resumed.steps[2:]] == [same(s) for s in full.steps[2:]]
    # The time spent before the crash counts: a resumed run's planning time includes it.
    assert 0 < partial.summary.planning_seconds <= full.summary.planning_seconds
    assert resumed.summary.planning_seconds > partial.summary.planning_seconds
    assert set(partial.summary.bound_seconds) >= {"stab", "pose", "seq"}


def test_a_plan_with_paths_embeds_its_robots_and_replays_without_violations(
    tower: Design,
) -> None:
    """The product's path (planner.run): paths on, the plan's JSON alone is enough to replay
    it, and the holds follow the paths' own switch times (the mobile robot takes the element
    at the handover switch, not before)."""
    from planner.run import plan_design as run_plan
    from planner.verify import verify_plan

    plan = Plan.from_json(run_plan(tower, {"paths": True, "t_subgoal": 60}).to_json())
    assert plan.status == "complete", plan.summary.failures
    assert plan.robots, "the plan embeds the fleet it was planned with"
    for step in plan.steps:
        crane, mobile = step.holding
        handover = next(a for a in step.actions if a.action == "handover")
        assert crane.t_end == pytest.approx(handover.t_end)
        assert mobile.t_start == pytest.approx(handover.t_end)
        assert mobile.t_end == pytest.approx(step.duration)
        assert max(t.t[-1] for t in step.trajectories) == pytest.approx(step.duration)
    report = verify_plan(plan, tower)
    assert report.ok, report.violations[:3]
