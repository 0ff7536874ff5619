"""One plan's scene: how each element is drawn, and the viser handles a frame updates."""

from __future__ import annotations

import socket
from collections.abc import Iterator

import numpy as np
import pytest
import viser
from frontend_helpers import make_step

from frontend import _colours as C
from frontend._scene import PlanScene, element_looks, scene_bounds, side_by_side_offset
from frontend._timeline import Frame, Timeline
from planner import Design
from planner.robots.fleet import Fleet


def _frame(placed: set[str], k: int = 0) -> Frame:
    return Frame(k, 0.0, frozenset(placed), None, {}, None)


def test_looks_of_placed_ghost_candidate_set_aside_and_selected() -> None:
    ids = ["a", "b", "c", "d", "e"]
    looks = element_looks(
        ids,
        _frame({"a", "e"}),
        {"a": (1, 2, 3), "e": (4, 5, 6)},
        candidates=["b"],
        set_aside=["c"],
        selected="e",
    )
    assert looks["a"].color == (1, 2, 3)
    assert looks["a"].opacity is None and looks["a"].visible
    assert looks["b"].color == C.CANDIDATE and looks["b"].opacity == C.CANDIDATE_OPACITY
    assert looks["c"].color == C.SET_ASIDE
    assert looks["d"].color == C.GHOST and looks["d"].visible
    assert looks["e"].color == C.SELECTED and looks["e"].opacity is None
    hidden = element_looks(ids, _frame(set()), {}, ghosts=False)
    assert not hidden["d"].visible


def test_plans_side_by_side_do_not_overlap(wall_design: Design, wall_fleet: Fleet) -> None:
    b = scene_bounds(wall_design, wall_fleet)
    assert np.all(b[0] <= wall_design.bbox[0]) and np.all(b[1] >= wall_design.bbox[1])
    shift = side_by_side_offset(b, b)
    assert shift[0] > b[1, 0] - b[0, 0] and shift[1] == 0.0


@pytest.fixture(scope="module")
def server() -> Iterator[viser.ViserServer]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    srv = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    yield srv
    srv.stop()


def test_a_frame_moves_the_carried_element_and_the_robots(
    server: viser.ViserServer, wall_design: Design, wall_fleet: Fleet
) -> None:
    clicked: list[str] = []
    scene = PlanScene(
        server.scene, "/t", wall_design, wall_fleet, np.zeros(3), clicked.append, title="A"
    )
    # Configurations the real robots can take: home, shifted a little per switch.
    home = wall_fleet.home()
    steps = [make_step(0, "left", base=home), make_step(1, "right", base=home)]
    timeline = Timeline(home, steps)

    def tool(agent: str, q: np.ndarray) -> np.ndarray:
        return wall_fleet.robot(agent).tool_pose(q)

    frame = timeline.frame(1, 0.5, tool)
    looks = element_looks(scene.ids, frame, {"left": (10, 20, 30), "right": (40, 50, 60)})
    scene.show(frame, looks)
    left, right, top = (scene._elements[e] for e in ("left", "right", "top"))
    assert tuple(left.color) == (10, 20, 30) and left.opacity is None
    assert tuple(top.color) == C.GHOST and top.opacity == C.GHOST_OPACITY
    assert frame.moving is not None and frame.moving.element == "right"
    assert np.allclose(right.position, frame.moving.T_world_element[:3, 3])
    crane = wall_fleet.robot("crane")
    T_hook = crane.shape_poses(frame.configurations["crane"])[0]
    assert np.allclose(scene._shapes["crane"][0].position, T_hook[:3, 3])
    # Back at the end: the element goes to its target pose.
    end = timeline.frame(2, 0.0, tool)
    scene.show(end, element_looks(scene.ids, end, {}))
    target = wall_design.element("right").T_world_element[:3, 3]
    assert np.allclose(right.position, target)
