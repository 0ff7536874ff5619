"""The robot file: schema, design-relative sizes, the default fleet's reach, covering capsules."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from helpers import SHARED_DESIGNS
from hypothesis import given, settings
from hypothesis import strategies as st

import planner
from planner.robots import (
    FleetSpec,
    RobotFileError,
    default_fleet_spec,
    fleet_json_schema,
    load_fleet,
    parse_fleet,
    reach_of,
    resolve_fleet,
    unreachable,
)
from planner.robots.shapes import Shape


@pytest.fixture(scope="module")
def wall():
    return planner.load_design(SHARED_DESIGNS / "wall_52")


def _doc() -> dict:
    return default_fleet_spec().model_dump(mode="json")


def test_default_fleet_has_the_papers_two_agents(wall) -> None:
    fleet = load_fleet(wall)
    assert fleet.crane.n_dof == 6 and fleet.mobile.n_dof == 6
    assert fleet.crane.joint_names == ("x", "y", "z", "yaw", "roll", "pitch")
    # §V-B: small roll and pitch of the hook; the arm bends no further than 90°.
    i = fleet.crane.joint_names.index("roll")
    assert fleet.crane.upper[i] <= 0.1 + 1e-12 and fleet.crane.lower[i] >= -0.1 - 1e-12
    j = fleet.mobile.joint_names.index("shoulder")
    assert fleet.mobile.upper[j] <= np.pi / 2 + 1e-3
    for r in fleet.robots:
        assert r.within_limits(r.home)


def test_default_fleet_reaches_every_target_and_the_stock(wall) -> None:
    fleet = load_fleet(wall)
    assert unreachable(fleet, wall) == {}
    reach = reach_of(fleet.mobile)
    assert reach.tool_box[1, 2] >= wall.bbox[1, 2]


def test_sizes_follow_the_design(wall) -> None:
    fleet = load_fleet(wall)
    x = fleet.crane.joint_names.index("x")
    assert fleet.crane.lower[x] == pytest.approx(fleet.extent.x_min - 3.0)
    assert fleet.crane.upper[x] == pytest.approx(fleet.extent.x_max + 3.0)
    lift = fleet.mobile.joint_names.index("lift")
    assert fleet.mobile.upper[lift] == pytest.approx(fleet.extent.height + 0.5)
    rope = next(s for s in fleet.crane.shapes if s.name == "rope")
    assert rope.dims[1] == pytest.approx(fleet.extent.height + 12.0)


def test_a_small_crane_leaves_elements_out_of_reach(wall) -> None:
    doc = _doc()
    crane = next(r for r in doc["robots"] if r["role"] == "crane")
    crane["joints"][0]["limits"] = {"lower": -3.0, "upper": 2.0}  # x ends at 2 m
    fleet = resolve_fleet(parse_fleet(doc), wall)
    out = unreachable(fleet, wall)
    far = [e.id for e in wall.elements if e.com_world[0] > 2.0]
    assert set(far) <= set(out)
    eid = far[0]
    assert f"element {eid!r}" in out[eid] and "out of reach" in out[eid]


def test_the_file_round_trips_through_yaml(wall) -> None:
    text = yaml.safe_dump(_doc())
    spec = parse_fleet(text)
    assert isinstance(spec, FleetSpec)
    a, b = load_fleet(wall), resolve_fleet(spec, wall)
    for ra, rb in zip(a.robots, b.robots, strict=True):
        np.testing.assert_allclose(ra.lower, rb.lower)
        np.testing.assert_allclose(ra.tool_pose(ra.home), rb.tool_pose(rb.home))


def test_schema_is_published() -> None:
    schema = fleet_json_schema()
    assert "robots" in schema["properties"]


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda d: d["robots"].pop(0), "role 'crane'"),
        (lambda d: d["robots"][0]["shapes"][0].update(link="nowhere"), "unknown link"),
        (lambda d: d["robots"][0]["joints"][0].update(axis=[0, 0, 0]), "axis is zero"),
        (lambda d: d["robots"][0]["shapes"][0].pop("radius"), "needs 'radius'"),
        (lambda d: d["robots"][1]["joints"][1].update(type="helical"), "type"),
    ],
)
def test_bad_files_name_the_problem(edit, words: str) -> None:
    doc = copy.deepcopy(_doc())
    edit(doc)
    with pytest.raises(RobotFileError) as info:
        parse_fleet(doc)
    assert words in str(info.value)


def test_limits_that_cross_for_a_design_are_an_error(wall) -> None:
    doc = _doc()
    doc["robots"][0]["joints"][2]["limits"] = {"lower": {"ref": "top_z"}, "upper": 0.0}
    with pytest.raises(RobotFileError, match="lower limit"):
        resolve_fleet(parse_fleet(doc), wall)


def test_not_yaml_is_an_error() -> None:
    with pytest.raises(RobotFileError):
        parse_fleet("robots: [unclosed")


@settings(max_examples=60, deadline=None)
@given(
    kind=st.sampled_from(["box", "capsule", "cylinder", "sphere"]),
    dims=st.tuples(*[st.floats(0.02, 3.0)] * 3),
    seed=st.integers(0, 10_000),
)
def test_covering_capsules_contain_the_shape(kind: str, dims, seed: int) -> None:
    """Every point of the shape lies inside one of its covering capsules."""
    rng = np.random.default_rng(seed)
    d = np.array(dims)
    if kind == "sphere":
        d = np.array([d[0], 0, 0])
        u = rng.normal(size=(300, 3))
        pts = d[0] * u / np.linalg.norm(u, axis=1, keepdims=True) * rng.uniform(0, 1, (300, 1))
    elif kind in ("capsule", "cylinder"):
        d = np.array([d[0], d[1], 0])
        ang = rng.uniform(0, 2 * np.pi, 300)
        rad = d[0] * np.sqrt(rng.uniform(0, 1, 300))
        pts = np.stack(
            [rad * np.cos(ang), rad * np.sin(ang), rng.uniform(-1, 1, 300) * d[1] / 2], 1
        )
    else:
        pts = rng.uniform(-0.5, 0.5, (300, 3)) * d
        pts = np.concatenate([pts, np.array(np.meshgrid(*[[-0.5, 0.5]] * 3)).reshape(3, -1).T * d])
    shape = Shape("s", kind, 0, np.eye(4), d)  # type: ignore[arg-type]
    segs, radii = shape.covering_capsules()
    a, b = segs[:, 0], segs[:, 1]
    ab = b - a
    t = np.clip(
        np.einsum("nk,mk->nm", pts, ab) - np.einsum("mk,mk->m", a, ab),
        0,
        None,
    ) / np.maximum(np.einsum("mk,mk->m", ab, ab), 1e-12)
    t = np.clip(t, 0, 1)
    closest = a[None] + t[..., None] * ab[None]
    dist = np.linalg.norm(pts[:, None] - closest, axis=2)
    assert np.all((dist <= radii[None] + 1e-9).any(axis=1))


def test_pinocchio_geometry_follows_the_shapes(wall) -> None:
    import pinocchio as pin

    rng = np.random.default_rng(3)
    for robot in load_fleet(wall).robots:
        gm = robot.geometry_model()
        data, gdata = robot.model.createData(), pin.GeometryData(gm)
        for _ in range(10):
            q = rng.uniform(robot.lower, robot.upper)
            pin.updateGeometryPlacements(robot.model, data, gm, gdata, q)
            for k, T in enumerate(robot.shape_poses(q)):
                np.testing.assert_allclose(gdata.oMg[k].homogeneous, T, atol=1e-12)


def test_a_convex_shape_is_covered_and_collides(wall) -> None:
    import coal

    from planner.meshes import shape_geometry

    doc = _doc()
    crane = next(r for r in doc["robots"] if r["role"] == "crane")
    pts = [[0.0, 0.0, 0.0], [0.4, 0.0, 0.0], [0.0, 0.3, 0.0], [0.0, 0.0, 0.5], [0.3, 0.3, 0.4]]
    crane["shapes"].append({"name": "tag", "link": "pitch", "type": "convex", "vertices": pts})
    robot = resolve_fleet(parse_fleet(doc), wall).crane
    tag = next(s for s in robot.shapes if s.name == "tag")
    segs, radii = tag.covering_capsules()
    for p in np.array(pts):  # every point inside the covering capsule
        a, b = segs[0]
        t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
        assert np.linalg.norm(p - (a + t * (b - a))) <= radii[0] + 1e-9
    geom = shape_geometry(tag)
    o1 = coal.CollisionObject(geom, coal.Transform3s())
    o2 = coal.CollisionObject(
        coal.Sphere(0.05), coal.Transform3s(np.eye(3), np.array([0.1, 0.1, 0.1]))
    )
    res = coal.CollisionResult()
    coal.collide(o1, o2, coal.CollisionRequest(), res)
    assert res.isCollision()


def test_a_flat_convex_shape_is_refused(wall) -> None:
    doc = _doc()
    crane = next(r for r in doc["robots"] if r["role"] == "crane")
    flat = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]
    crane["shapes"].append({"name": "flat", "link": "pitch", "type": "convex", "vertices": flat})
    with pytest.raises(RobotFileError, match="flat"):
        resolve_fleet(parse_fleet(doc), wall)
