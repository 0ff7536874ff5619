"""The receding-horizon loop end to end on a small design: real P_stab, P_pose and P_seq."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
from helpers import box

from planner import Design, load_design
from planner.backtrack import going_back, pose_probe, urgent
from planner.bounds.base import BoundStatus
from planner.bounds.wayin import WayIn
from planner.config import HorizonConfig, PlannerConfig, SearchConfig, StabConfig, WayInConfig
from planner.deadline import CancelToken, Deadline
from planner.horizon import run_horizon
from planner.logic import domain_of
from planner.nlp.workspace import Workspace
from planner.plan import Backtrack, BoundTiming, Plan, PlanStep
from planner.robots import load_fleet
from planner.scene import Scene
from planner.search import SearchContext, SubgoalResult, _urgent_orders, candidate_orders
from tests.planner.conftest import WALLS

CONFIG = PlannerConfig(horizon=HorizonConfig(paths=False, t_subgoal=40.0))


def test_plans_every_element_in_a_standing_order(tower: Design) -> None:
    events: list[dict] = []
    plan = run_horizon(tower, CONFIG, on_event=events.append)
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
    full = run_horizon(tower, CONFIG)
    partial = full.model_copy(update={"steps": full.steps[:2], "status": "partial"})
    partial = partial.model_copy(
        update={"summary": full.summary.model_copy(update={"horizon": full.summary.horizon[:2]})}
    )
    resumed = run_horizon(tower, CONFIG, resume=partial)
    assert [s.element for s in resumed.steps] == [s.element for s in full.steps]
    for a, b in zip(resumed.steps[2:], full.steps[2:], strict=True):
        assert a.trajectories == b.trajectories  # same seeds, same start: the same solution


def test_cancel_stops_the_run(tower: Design) -> None:
    token = CancelToken()

    def on_event(event: dict) -> None:
        if event["type"] == "subgoal_solved":
            token.cancel()

    plan = run_horizon(
        tower,
        CONFIG,
        on_event=on_event,
        deadline=Deadline.never(token),
    )
    assert plan.status == "cancelled" and len(plan.steps) == 1


def test_a_run_whose_subgoals_run_out_of_time_says_so(tower: Design) -> None:
    events: list[dict] = []
    hurried = replace(CONFIG, horizon=replace(CONFIG.horizon, t_subgoal=1e-9))  # before P_stab
    plan = run_horizon(tower, hurried, on_event=events.append)
    assert plan.status == "failed" and not plan.steps
    # Tried three times, not set aside as unstable; every part told why.
    failed = [e for e in events if e["type"] == "subgoal_failed"]
    assert len(failed) == 3 and all("budget ran out in P_stab" in e["reason"] for e in failed)
    assert {f.element for f in plan.summary.failures} == {"a", "b", "c", "d"}
    assert all("give the subgoals more time" in f.reason for f in plan.summary.failures)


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
    plan = run_horizon(design, PlannerConfig(horizon=HorizonConfig(paths=False, t_subgoal=15)))
    assert plan.status == "failed" and not plan.steps
    reasons = {f.element: f for f in plan.summary.failures}
    assert set(reasons) == {"a", "b"}
    assert reasons["a"].bound in ("pose", "seq") and "'a'" in reasons["a"].reason
    assert "could not be placed" in reasons["b"].reason and "a" in reasons["b"].reason


def test_checkpoint_file_resumes_like_the_plan(tower: Design, tmp_path: Path) -> None:
    from planner.checkpoint import CheckpointWriter, partial_plan, read_events

    ckpt = tmp_path / "run.ckpt"
    writer = CheckpointWriter(ckpt, tower.name, tower.content_hash, {})
    full = run_horizon(tower, CONFIG, on_event=writer)
    lines = ckpt.read_text().splitlines()
    # a crash while writing the third subgoal: keep two, tear the third line
    ckpt.write_text("\n".join(lines[:3]) + "\n" + lines[3][: len(lines[3]) // 2])
    partial = partial_plan(read_events(ckpt))
    assert [s.element for s in partial.steps] == [s.element for s in full.steps[:2]]
    resumed = run_horizon(tower, CONFIG, resume=partial)

    def same(step: object) -> dict:  # everything but the wall-clock timings
        return step.model_dump(exclude={"timings"})  # type: ignore[attr-defined]

    assert [same(s) for s in resumed.steps[2:]] == [same(s) for s in full.steps[2:]]
    # The time spent before the crash counts: a resumed run's planning time includes it.
    assert 0 < partial.summary.planning_seconds <= full.summary.planning_seconds
    assert resumed.summary.planning_seconds > partial.summary.planning_seconds
    assert set(partial.summary.bound_seconds) >= {"stab", "pose", "seq"}


@pytest.mark.slow  # a plan with paths: 8 s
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


def _steps_of(*groups: tuple[str, ...]) -> list[PlanStep]:
    """Steps placing the groups' elements in turn, one subgoal per group."""
    out: list[PlanStep] = []
    for g, group in enumerate(groups):
        out += [PlanStep(order=len(out) + i, subgoal=g, element=e) for i, e in enumerate(group)]
    return out


def _failed(element: str, bound: str) -> SubgoalResult:
    return SubgoalResult(
        BoundStatus.INFEASIBLE, (), None, None, None, (), 1, failed={element: (bound, "no path")}
    )


@pytest.fixture(scope="module")
def well_ctx(well: Design) -> SearchContext:
    fleet = load_fleet(well)
    ws = Workspace(well, fleet, Scene(well, fleet))
    # narrow=1: shut in is no way in at all (the well alone leaves the block a few directions).
    way = WayIn(well, ws.scene, ws.meshes, WayInConfig(narrow=1))
    return SearchContext(well, domain_of(well), ws, None, way)


def test_the_run_goes_back_to_before_the_lid_that_shut_a_failed_part_in(
    well_ctx: SearchContext,
) -> None:
    """A block in a well whose motion failed after the lid closed the well: the run undoes the
    lid (and what came after it) to place the block first — only for a part shut in, only for
    a geometric bound, once per part, and no deeper than it is allowed to."""
    walls = sorted(WALLS)
    steps = _steps_of(*[(w,) for w in walls], ("far",), ("lid",), ("more",))
    tried_on = 6  # the block failed after the lid (step 5) had been placed
    back = going_back(well_ctx, steps, tried_on, _failed("block", "paths"), (), 40)
    assert back is not None
    assert (back.keep, back.undone, back.elements) == (5, 2, ["block"])
    assert "no way in after lid, step 5" in back.reason
    # Tried before the lid: the block had a way in, its failure was not the structure's doing.
    assert going_back(well_ctx, steps, 5, _failed("block", "paths"), (), 40) is None
    assert going_back(well_ctx, steps, tried_on, _failed("block", "stab"), (), 40) is None
    assert going_back(well_ctx, steps, tried_on, _failed("block", "seq"), (), 0) is None
    # The lid was itself gone back for, but the block does not shut it in: undone again.
    lid = [Backtrack(keep=5, undone=1, elements=["lid"])]
    back = going_back(well_ctx, steps, tried_on, _failed("block", "paths"), lid, 40)
    assert back is not None and (back.keep, back.elements) == (5, ["block"])
    # The lid placed in one subgoal with "far": the whole subgoal is undone.
    joint = _steps_of(*[(w,) for w in walls], ("far", "lid"))
    back = going_back(well_ctx, joint, 6, _failed("block", "pose"), (), 40)
    assert back is not None and (back.keep, back.undone) == (4, 2)
    # With the default threshold the well's few directions count as shut: back before the
    # fourth wall.
    n_well = well_ctx.way.free_directions("block", WALLS, limit=None)  # type: ignore[union-attr]
    default = WayInConfig().narrow
    assert 0 < n_well < default
    wide = replace(well_ctx, way=replace(well_ctx.way, config=WayInConfig()))  # type: ignore[type-var]
    back = going_back(wide, steps, tried_on, _failed("block", "paths"), (), 40)
    assert back is not None and (back.keep, back.elements) == (3, ["block"])


def test_two_parts_that_shut_each_other_in_go_back_together(tube: Design) -> None:
    """b, gone back for, shuts a in, and a would shut b in: undoing b would only swap them.
    Both go back to before the roof, where a still gets in after b (from above)."""
    fleet = load_fleet(tube)
    ws = Workspace(tube, fleet, Scene(tube, fleet))
    way = WayIn(tube, ws.scene, ws.meshes, WayInConfig(narrow=1))
    ctx = SearchContext(tube, domain_of(tube), ws, None, way)
    steps = _steps_of(("side_n",), ("side_s",), ("end_w",), ("end_e",), ("roof",), ("b",))
    b = [Backtrack(keep=5, undone=1, elements=["b"])]
    back = going_back(ctx, steps, 6, _failed("a", "paths"), b, 40)
    assert back is not None and (back.keep, back.elements) == (4, ["a", "b"])
    assert "no way in after b and roof, step 4" in back.reason
    # b gone back for as often as it may: neither goes back.
    twice = [*b, Backtrack(keep=5, undone=1, elements=["b"])]
    assert going_back(ctx, steps, 6, _failed("a", "paths"), twice, 40) is None


def test_a_part_goes_back_only_so_often(well_ctx: SearchContext) -> None:
    """Gone back for once to before the lid, placed, and shut in again (the lid placed once
    more after it): back again, but not a third time, and not at all with one allowed."""
    walls = sorted(WALLS)
    steps = _steps_of(*[(w,) for w in walls], ("far",), ("lid",), ("more",))
    first = Backtrack(keep=5, undone=2, elements=["block"])
    back = going_back(well_ctx, steps, 6, _failed("block", "paths"), [first], 40)
    assert back is not None and (back.keep, back.elements) == (5, ["block"])
    twice = [first, back]
    assert going_back(well_ctx, steps, 6, _failed("block", "paths"), twice, 40) is None
    one = going_back(well_ctx, steps, 6, _failed("block", "paths"), [first], 40, per_part=1)
    assert one is None


def test_a_part_that_cannot_be_posed_goes_back_to_before_the_placement_that_took_its_pose(
    well_ctx: SearchContext,
) -> None:
    """The block's P_pose failed for the first time while its way in is open (before the lid):
    with a probe, the run goes back to before the latest placement without which the probe
    poses it (bisected over the last steps: near the block or not, the robot reaches past it),
    and without a probe, for another bound, or at a later failure, not at all."""
    walls = sorted(WALLS)
    steps = _steps_of(*[(w,) for w in walls], ("far",))
    asked: list[list[str]] = []

    def probe(element: str, structure: list[str]) -> bool:
        asked.append(list(structure))
        return walls[2] not in structure

    back = going_back(well_ctx, steps, 5, _failed("block", "pose"), (), 40, probe=probe)
    assert back is not None and (back.keep, back.elements) == (2, ["block"])
    assert f"no pose after {walls[2]}, step 2" in back.reason
    assert asked == [[], walls[:2], walls[:3]]
    # "far" taking the pose: found though it is not near the block.
    asked.clear()
    far = going_back(
        well_ctx, steps, 5, _failed("block", "pose"), (), 40, probe=lambda e, s: "far" not in s
    )
    assert far is not None and far.keep == 4
    # Posed on none of the last 2 steps' structures: not the last steps' doing.
    assert going_back(well_ctx, steps, 5, _failed("block", "pose"), (), 2, probe=probe) is None
    assert going_back(well_ctx, steps, 5, _failed("block", "pose"), (), 40) is None
    assert going_back(well_ctx, steps, 5, _failed("block", "paths"), (), 40, probe=probe) is None
    # Its pose failed before, in a step's subgoal: probed then, not again.
    failed = BoundTiming(bound="pose", seconds=1.0, outcome="infeasible", candidate=["block"])
    steps[4] = steps[4].model_copy(update={"timings": [failed]})
    assert going_back(well_ctx, steps, 5, _failed("block", "pose"), (), 40, probe=probe) is None


@pytest.mark.slow  # P_pose between the walls: 14 s
def test_the_pose_probe_is_p_pose_on_the_structure_it_is_given(well_ctx: SearchContext) -> None:
    """The real probe: the block in the open well can be posed, under the lid it cannot.

    Between the walls P_pose needs about 11 attempts, 2 s of CPU here — P_pose's own t_max: a
    slower or busier core failed the test at times, so the probe gets more time than that."""
    home = well_ctx.workspace.fleet.home()
    config = PlannerConfig()
    config = replace(config, pose=replace(config.pose, t_max=6.0))
    probe = pose_probe(well_ctx, config, home, Deadline.never())
    assert probe("far", [])
    assert probe("block", sorted(WALLS))
    assert not probe("block", [*WALLS, "lid"])


def test_a_part_gone_back_for_is_urgent_until_placed_set_aside_or_failed_again() -> None:
    back = Backtrack(keep=2, undone=3, elements=["u", "v"])
    steps = _steps_of(("a",), ("b",))
    assert urgent(steps, [back], set()) == {"u", "v"}
    assert urgent(steps, [back], {"v"}) == {"u"}
    assert urgent([*steps, *_steps_of(("u",))[:0]], [], set()) == set()
    failed = BoundTiming(bound="rrt", seconds=1.0, outcome="infeasible", candidate=["u"])
    later = PlanStep(order=2, subgoal=2, element="c", timings=[failed])
    assert urgent([*steps, later], [back], set()) == {"v"}
    # A failure from before the run went back does not count.
    early = PlanStep(order=1, subgoal=1, element="b", timings=[failed])
    assert urgent([steps[0], early], [back], set()) == {"u", "v"}
    placed = PlanStep(order=2, subgoal=2, element="u")
    assert urgent([*steps, placed], [back], set()) == {"v"}


def test_an_urgent_part_is_tried_first_even_when_p_stab_ranks_it_out(
    well_ctx: SearchContext,
) -> None:
    placed = WALLS | {"far"}
    search = SearchConfig(stab=StabConfig(check_statics=False))
    found, _, _ = candidate_orders(well_ctx, placed, frozenset(), 1, search, Deadline.never())
    lid_only = [item for item in found if item[1] == ("lid",)]
    first = _urgent_orders(
        well_ctx, lid_only, placed, frozenset(), 1, frozenset({"block"}), search, Deadline.never()
    )
    assert [o for _, o, _ in first] == [("block",)]


def test_a_checkpoint_undoes_the_steps_the_run_went_back_over(tmp_path: Path) -> None:
    from planner.checkpoint import CheckpointWriter, partial_plan, read_events

    ckpt = tmp_path / "run.ckpt"
    write = CheckpointWriter(ckpt, "d", "h", {})
    for s in _steps_of(("a",), ("b",), ("c",)):
        write({"type": "subgoal_solved", "n_h": 1, "steps": [s.model_dump()]})
    write({"type": "set_aside", "failures": [{"element": "u", "bound": "rrt", "reason": "r"}]})
    back = Backtrack(keep=1, undone=2, elements=["u"], reason="why")
    write({"type": "backtrack", **back.model_dump(), "parts_placed": 1, "elapsed": 3.0})
    again = PlanStep(order=1, subgoal=1, element="u")
    write({"type": "subgoal_solved", "n_h": 1, "steps": [again.model_dump()]})
    partial = partial_plan(read_events(ckpt))
    assert [s.element for s in partial.steps] == ["a", "u"]
    assert partial.summary.horizon == [1, 1]
    assert partial.summary.failures == []
    assert partial.summary.backtracks == [back]
    # A resumed run's checkpoint starts from the state carried over (montage plan --resume).
    carried = tmp_path / "resumed.ckpt"
    write = CheckpointWriter(carried, "d", "h", {})
    for s in partial.steps:
        write({"type": "subgoal_solved", "n_h": 1, "steps": [s.model_dump()]})
    write({"type": "resumed", "retries": {"x": 1}, "backtracks": [back.model_dump()]})
    again = partial_plan(read_events(carried))
    assert [s.element for s in again.steps] == ["a", "u"]
    assert again.summary.retries == {"x": 1} and again.summary.backtracks == [back]


def test_a_budget_running_out_in_p_stab_lowers_the_horizon_before_the_run_stops(
    tower: Design,
) -> None:
    events: list[dict] = []
    hurried = replace(CONFIG, horizon=replace(CONFIG.horizon, t_subgoal=1e-9, n_max=3))
    plan = run_horizon(tower, hurried, on_event=events.append)
    drops = [e["n_h"] for e in events if e["type"] == "horizon"]
    assert drops[:2] == [2, 1]  # n_h 3 → 2 → 1, then the three tries at n_h = 1
    failed = [e for e in events if e["type"] == "subgoal_failed"]
    assert [e["n_h"] for e in failed] == [3, 2, 1, 1, 1]
    assert plan.status == "failed"
    assert all("give the subgoals more time" in f.reason for f in plan.summary.failures)
