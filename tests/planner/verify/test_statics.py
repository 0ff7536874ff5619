"""The replay's own equilibrium LP (planner.verify.statics) on real designs: what stands
stands, what cannot stand is found, and growing the structure part by part (a change of the
forces near the new part) gives the verdict of solving each state whole."""

from __future__ import annotations

import pytest
from helpers import REPO, SHARED_DESIGNS

from planner import load_design
from planner.design import Design
from planner.verify.statics import Equilibrium, stands


@pytest.fixture(scope="module")
def wall() -> Design:
    return load_design(SHARED_DESIGNS / "wall_52")


@pytest.fixture(scope="module")
def arch() -> Design:
    return load_design(REPO / "samples" / "arch-15.zip")


def _by_height(design: Design) -> list[str]:
    return [e.id for e in sorted(design.elements, key=lambda e: (e.com_world[2], e.id))]


def test_the_whole_wall_stands_and_so_does_each_course_on_the_last(wall: Design) -> None:
    assert stands(wall, [e.id for e in wall.elements])
    eq = Equilibrium(wall)
    assert all(eq.add(e)[0] for e in _by_height(wall))
    assert eq.solves < 2 * len(wall.elements)  # mostly one small LP per block


def test_a_wall_without_its_foundations_does_not_stand(wall: Design) -> None:
    """A dirty copy of the state: the supports left out, the courses above float."""
    upper = [e.id for e in wall.elements if not e.marked_support]
    assert upper and not stands(wall, upper)
    eq = Equilibrium(wall)
    ok, why = eq.add(upper[0])
    assert not ok and repr(upper[0]) in why and "nothing placed" in why


def test_an_arch_stands_closed_and_falls_open(arch: Design) -> None:
    ids = [e.id for e in arch.elements]
    assert stands(arch, ids)
    voussoirs = sorted(i for i in ids if i.startswith("v-"))
    keystone = voussoirs[len(voussoirs) // 2]
    assert not stands(arch, [i for i in ids if i != keystone])
    # Held at the crown, the open arch stands: what a temporary support is for.
    neighbours = {voussoirs[len(voussoirs) // 2 - 1], voussoirs[len(voussoirs) // 2 + 1]}
    assert stands(arch, [i for i in ids if i != keystone], fixed=neighbours)


@pytest.mark.parametrize("name", ["arch", pytest.param("wall", marks=pytest.mark.slow)])
def test_growing_part_by_part_agrees_with_solving_each_state_whole(
    name: str, arch: Design, wall: Design
) -> None:
    design = {"arch": arch, "wall": wall}[name]
    order = _by_height(design)
    eq = Equilibrium(design)
    for k, e in enumerate(order):
        grown, _ = eq.add(e)
        assert grown == stands(design, order[: k + 1]), (e, k)
        if not grown:
            break  # from here on the replay takes the part as held
    assert name != "arch" or not grown  # the arch's half-built states need support
