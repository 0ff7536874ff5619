"""The replay's own inside test and depths (planner.verify.geometry) against trimesh, on a
tilted voussoir of the arch and a hollow cassette of the pavilion."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from helpers import REPO

from planner import load_design
from planner.verify.geometry import Meshes
from planner.verify.robots import VShape


@pytest.mark.parametrize(("sample", "eid"), [("arch-15", "v-03"), ("pavilion-376", "seg-100")])
def test_inside_agrees_with_trimesh_around_real_elements(sample: str, eid: str) -> None:
    design = load_design(REPO / "samples" / f"{sample}.zip")
    e = design.element(eid)
    T = e.T_world_element
    V = e.vertices @ T[:3, :3].T + T[:3, 3]
    lo, hi = V.min(axis=0), V.max(axis=0)
    P = np.random.default_rng(1).uniform(lo - 0.05, hi + 0.05, size=(400, 3))
    expected = trimesh.Trimesh(V, e.faces).contains(P)
    assert expected.any() and not expected.all()
    assert (Meshes(design).inside(eid, T, P) == expected).all()


def test_a_sphere_sinking_into_a_block_reads_its_depth() -> None:
    design = load_design(REPO / "samples" / "wall-40.zip")
    e = design.element("c00-b03")
    top = float(e.vertices_world[:, 2].max())
    ball = VShape("ball", "sphere", 0, np.eye(4), 0.1, 0.0, np.zeros(3), np.zeros((0, 3)), 0.1)
    meshes = Meshes(design)
    for depth in (-0.01, 0.002, 0.02, 0.15):  # 0.15: the centre 5 cm inside
        T = np.eye(4)
        T[:3, 3] = [*e.T_world_element[:2, 3], top + 0.1 - depth]
        assert meshes.shape_depth(ball, T, e.id, e.T_world_element) == pytest.approx(
            depth, abs=1e-6
        )
