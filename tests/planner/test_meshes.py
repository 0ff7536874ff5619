"""The one coal adapter of the planner: nothing else in the planner imports coal but the
independent replay (planner/verify/, which has its own), no bound imports the replay, the
replay imports nothing of the bounds' libraries, and the adapter's objects and queries measure
what they say (property tests)."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
from helpers import REPO
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.meshes import (
    box_object,
    capsule_object,
    collides,
    collision_request,
    copy_at,
    ground_object,
    nearest,
    place,
    separation,
)

PLANNER = REPO / "planner"


def _imported(path: Path) -> set[str]:
    """Every module a file imports, at the top or inside a function (``from a import b`` gives
    ``a`` and ``a.b``)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module is not None and node.level == 0:
            out.add(node.module)
            out |= {f"{node.module}.{alias.name}" for alias in node.names}
    return out


def _importers(prefix: str) -> list[str]:
    """The planner's files (relative to the repository) that import ``prefix`` or a submodule."""
    return sorted(
        str(p.relative_to(REPO))
        for p in PLANNER.rglob("*.py")
        if any(m == prefix or m.startswith(prefix + ".") for m in _imported(p))
    )


def test_only_the_meshes_module_and_the_replay_import_coal() -> None:
    users = _importers("coal")
    assert "planner/meshes.py" in users
    assert [
        u for u in users if u != "planner/meshes.py" and not u.startswith("planner/verify/")
    ] == []
    assert any(u.startswith("planner/verify/") for u in users)


#: What the bounds are built of: the replay shares none of it (a second opinion that reused
#: the first one's geometry, contact rule or kinematics would share its blind spots).
BOUNDS_LIBRARIES = (
    "planner.bounds",
    "planner.nlp",
    "planner.meshes",
    "planner.contact_rules",
    "planner.sampling",
    "planner.scene",
    "planner.robots",
    "planner.stability",
)


def test_the_replay_imports_nothing_the_bounds_are_built_of() -> None:
    files = sorted((PLANNER / "verify").rglob("*.py"))
    assert len(files) >= 5
    for path in files:
        for module in _imported(path):
            bad = [p for p in BOUNDS_LIBRARIES if module == p or module.startswith(p + ".")]
            assert not bad, f"{path.relative_to(REPO)} imports {module}"
        # Relative imports would hide from the check above: the package uses none.
        tree = ast.parse(path.read_text())
        assert not [n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level]


def test_no_bound_imports_the_replay() -> None:
    users = set(_importers("planner.verify"))
    bounds = {u for u in users if u.startswith(("planner/bounds/", "planner/nlp/"))}
    assert not bounds
    assert not users & {"planner/paths.py", "planner/horizon.py"}


def test_touching_is_not_colliding_under_the_tolerance() -> None:
    a = box_object(np.zeros(3), np.ones(3))
    b = box_object(np.array([0.999, 0.0, 0.0]), np.array([2.0, 1.0, 1.0]))  # 1 mm overlap
    assert collides(a, b)
    assert not collides(a, b, collision_request(3e-3))
    assert collides(a, b, collision_request(0.5e-3))
    d, p_a, p_b = nearest(a, b)
    assert np.isclose(d, -1e-3, atol=1e-9)
    assert p_a.shape == p_b.shape == (3,)


vec = st.tuples(*[st.floats(-2, 2)] * 3).map(np.array)


@settings(max_examples=100, deadline=None)
@given(a=vec, d=vec, radius=st.floats(0.01, 0.5), ground=st.floats(-5, -3))
def test_a_capsule_above_the_ground_is_its_lowest_end_less_its_radius_away(
    a: np.ndarray, d: np.ndarray, radius: float, ground: float
) -> None:
    capsule = capsule_object(np.stack([a, a + d]), radius)
    distance, normal = separation(capsule, ground_object(ground))
    expected = min(a[2], a[2] + d[2]) - radius - ground
    assert np.isclose(distance, expected, atol=1e-6)
    assert np.allclose(normal, [0.0, 0.0, 1.0], atol=1e-6)


@settings(max_examples=50, deadline=None)
@given(p=vec)
def test_a_moved_object_keeps_its_geometry_and_box(p: np.ndarray) -> None:
    box = box_object(np.zeros(3), np.ones(3))
    T = np.eye(4)
    T[:3, 3] = p
    moved = copy_at(box, T)  # the box's geometry about its centre, now centred at p
    probe = box_object(p - 0.1, p + 0.1)
    assert collides(moved, probe)
    place(box, T)
    assert np.isclose(nearest(box, probe)[0], nearest(moved, probe)[0])
