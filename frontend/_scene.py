"""One plan's part of a reviewer's 3D scene: the design in place, the stock area, both robots.

:func:`element_looks` decides how every element is drawn at a frame of the timeline (pure);
:class:`PlanScene` owns the viser handles of one plan in one client's scene and sends only what
changed since the last frame, so that scrubbing a 376-element pavilion stays cheap.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from frontend import _colours as C
from frontend._shapes import shape_mesh, wxyz_position
from frontend._timeline import Frame
from planner.design import Design
from planner.robots.fleet import Fleet

Array = NDArray[np.float64]

#: Metres between two plans shown side by side.
SIDE_BY_SIDE_GAP = 6.0
#: Metres above the tool where an agent's name floats.
LABEL_LIFT = 0.6


@dataclass(frozen=True)
class Look:
    """How one element is drawn: shown or not, colour, opacity (None: opaque)."""

    visible: bool
    color: C.RGB
    opacity: float | None


def element_looks(
    ids: Collection[str],
    frame: Frame,
    colours: Mapping[str, C.RGB],
    *,
    ghosts: bool = True,
    candidates: Collection[str] = (),
    set_aside: Collection[str] = (),
    selected: str | None = None,
) -> dict[str, Look]:
    """The look of every element at a frame.

    Placed and moving elements take their colour (order or ψ), the selected one the selection
    colour; unplaced ones are ghosts (or hidden), except the live candidates and the parts set
    aside, which are highlighted.
    """
    moving = frame.moving.element if frame.moving is not None else None
    out: dict[str, Look] = {}
    for e in ids:
        if e == moving or e in frame.placed:
            colour = C.SELECTED if e == selected else colours.get(e, C.GHOST)
            out[e] = Look(True, colour, None)
        elif e in set_aside:
            out[e] = Look(True, C.SET_ASIDE, C.SET_ASIDE_OPACITY)
        elif e in candidates:
            out[e] = Look(True, C.CANDIDATE, C.CANDIDATE_OPACITY)
        elif e == selected:
            out[e] = Look(True, C.SELECTED, 0.5)
        else:
            out[e] = Look(ghosts, C.GHOST, C.GHOST_OPACITY)
    return out


def scene_bounds(design: Design, fleet: Fleet | None = None) -> Array:
    """(2, 3) box around the design, its stock area and the robots' home positions."""
    pts = [design.bbox]
    cx, cy, cz = design.site.stock_center
    sx, sy = design.site.stock_size
    pts.append(np.array([[cx - sx / 2, cy - sy / 2, cz], [cx + sx / 2, cy + sy / 2, cz]]))
    if fleet is not None:
        for r in fleet.robots:
            p = r.tool_pose(r.home)[:3, 3]
            pts.append(np.array([p, p]))
    allp = np.concatenate(pts)
    return np.stack([allp.min(axis=0), allp.max(axis=0)])


def side_by_side_offset(left: Array, right: Array) -> Array:
    """(3,) shift that puts the ``right`` bounds beside the ``left`` ones along +x."""
    return np.array([left[1, 0] - right[0, 0] + SIDE_BY_SIDE_GAP, 0.0, 0.0])


class PlanScene:
    """The viser handles of one plan in one client's scene (call :meth:`show` per frame)."""

    def __init__(
        self,
        scene: Any,
        root: str,
        design: Design,
        fleet: Fleet,
        offset: Array,
        on_click: Callable[[str], None],
        title: str | None = None,
    ) -> None:
        self.scene = scene
        self.root = root
        self.design = design
        self.fleet = fleet
        self.ids = [e.id for e in design.elements]
        self.T_world = {e.id: e.T_world_element for e in design.elements}
        self.offset = np.asarray(offset, dtype=float)
        scene.add_frame(root, show_axes=False, position=tuple(offset))
        site = design.site
        cx, cy, cz = site.stock_center
        sx, sy = site.stock_size
        scene.add_box(
            f"{root}/stock",
            color=C.STOCK,
            dimensions=(sx, sy, 0.04),
            position=(cx, cy, cz + 0.02),
            cast_shadow=False,
            receive_shadow=False,
        )
        scene.add_label(f"{root}/stock/label", "stock area", position=(0.0, -sy / 2, 0.1))
        if title:
            top = design.bbox
            scene.add_label(
                f"{root}/title",
                title,
                position=(float(top[0, 0]), float(top[0, 1]), float(top[1, 2]) + 2.0),
                font_screen_scale=1.3,
            )
        self._elements: dict[str, Any] = {}
        self._looks: dict[str, Look] = {}
        self._displaced: set[str] = set()
        for i, e in enumerate(design.elements):
            wxyz, pos = wxyz_position(e.T_world_element)
            handle = scene.add_mesh_simple(
                f"{root}/elements/{i}",
                e.vertices,
                e.faces,
                color=C.GHOST,
                opacity=C.GHOST_OPACITY,
                flat_shading=True,
                cast_shadow=False,
                receive_shadow=False,
                wxyz=wxyz,
                position=pos,
            )
            handle.on_click(lambda _event, eid=e.id: on_click(eid))
            self._elements[e.id] = handle
            self._looks[e.id] = Look(True, C.GHOST, C.GHOST_OPACITY)
        self._shapes: dict[str, list[Any]] = {}
        self._labels: dict[str, Any] = {}
        for r in fleet.robots:
            colour = C.ROBOT.get(r.role, C.ROBOT_DEFAULT)
            handles = []
            for s in r.shapes:
                V, F = shape_mesh(s)
                handles.append(
                    scene.add_mesh_simple(
                        f"{root}/robots/{r.name}/{s.name}",
                        V,
                        F,
                        color=colour,
                        cast_shadow=False,
                        receive_shadow=False,
                    )
                )
            self._shapes[r.name] = handles
            self._labels[r.name] = scene.add_label(f"{root}/robots/{r.name}/label", r.name)

    def show(self, frame: Frame, looks: Mapping[str, Look]) -> None:
        """Draw a frame: element looks (changes only), the carried element, the robots."""
        for e, look in looks.items():
            handle = self._elements.get(e)
            old = self._looks.get(e)
            if handle is None or old == look:
                continue
            if old is None or old.visible != look.visible:
                handle.visible = look.visible
            if old is None or old.color != look.color:
                handle.color = look.color
            if old is None or old.opacity != look.opacity:
                handle.opacity = look.opacity
            self._looks[e] = look
        moving = frame.moving
        for e in list(self._displaced):
            if moving is None or moving.element != e:
                self._pose(e, self.T_world[e])
                self._displaced.discard(e)
        if moving is not None and moving.element in self._elements:
            self._pose(moving.element, moving.T_world_element)
            self._displaced.add(moving.element)
        for r in self.fleet.robots:
            q = frame.configurations.get(r.name)
            if q is None:
                continue
            poses = r.shape_poses(np.asarray(q, dtype=float))
            for handle, T in zip(self._shapes[r.name], poses, strict=True):
                handle.wxyz, handle.position = wxyz_position(T)
            tool = r.tool_pose(np.asarray(q, dtype=float))[:3, 3]
            self._labels[r.name].position = tool + np.array([0.0, 0.0, LABEL_LIFT])

    def _pose(self, element: str, T: Array) -> None:
        handle = self._elements[element]
        handle.wxyz, handle.position = wxyz_position(T)
