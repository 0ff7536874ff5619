"""Small designs with known statics, written as `montage.design/1` bundles and loaded for real.

Each builder writes box or voussoir meshes (trimesh) and a design.json into a folder and loads
it with :func:`planner.load_design`, so the contact interfaces the statics use are the ones the
real loader finds. Test modules are not importable from each other (importlib mode), so the
helpers reach them as fixtures.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
import pytest
import trimesh
from helpers import SHARED_DESIGNS

import planner
from planner.design import Design

SHARED = SHARED_DESIGNS
G = 9.81


def box(lo: Iterable[float], hi: Iterable[float]) -> trimesh.Trimesh:
    """An axis-aligned box mesh from its lower to its upper corner (m)."""
    a, b = np.asarray(list(lo), float), np.asarray(list(hi), float)
    T = trimesh.transformations.translation_matrix((a + b) / 2)
    return trimesh.creation.box(extents=b - a, transform=T)


def voussoir(r_in: float, r_out: float, t0: float, t1: float, depth: float) -> trimesh.Trimesh:
    """A voussoir of a semicircular arch in the x–z plane between angles t0 and t1 (rad)."""
    pts = [
        [r * np.cos(t), y, r * np.sin(t)]
        for r in (r_in, r_out)
        for t in (t0, t1)
        for y in (0.0, depth)
    ]
    return trimesh.convex.convex_hull(np.array(pts))


def write_bundle(
    folder: Path,
    meshes: dict[str, trimesh.Trimesh],
    *,
    supports: Iterable[str] = (),
    joint_model: str = "dry",
    friction: float = 0.6,
    material: str = "stone",
) -> Design:
    """Write meshes (world coordinates) and a design.json into ``folder`` and load it."""
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    supports = set(supports)
    elements = []
    for eid, mesh in meshes.items():
        mesh.export(folder / "meshes" / f"{eid}.obj")
        elements.append({"id": eid, "mesh": f"meshes/{eid}.obj", "support": eid in supports})
    doc = {
        "format": "montage.design/1",
        "name": folder.name,
        "material": material,
        "structure": {"joint_model": joint_model, "friction": friction},
        "site": {"ground_z": 0.0},
        "elements": elements,
    }
    (folder / "design.json").write_text(json.dumps(doc))
    return planner.load_design(folder)


Builder = Callable[..., Design]


@pytest.fixture(scope="session")
def build(tmp_path_factory: pytest.TempPathFactory) -> Builder:
    """``build(name, meshes, **options)``: a loaded design from meshes, in a fresh folder."""

    def make(name: str, meshes: dict[str, trimesh.Trimesh], **options: object) -> Design:
        return write_bundle(tmp_path_factory.mktemp(name), meshes, **options)  # type: ignore[arg-type]

    return make


def arch_meshes(n: int, r_mean: float, t_over_r: float, depth: float = 0.5) -> dict:
    """n voussoirs of a semicircular arch of mean radius r and thickness t = t_over_r · r."""
    t = t_over_r * r_mean
    th = np.linspace(np.pi, 0.0, n + 1)
    return {
        f"v{k}": voussoir(r_mean - t / 2, r_mean + t / 2, th[k], th[k + 1], depth) for k in range(n)
    }


@pytest.fixture(scope="session")
def wall_52() -> Design:
    """The curved block wall of compas_assembly (5 courses, bottom course on the ground)."""
    return planner.load_design(SHARED / "wall_52")


@pytest.fixture(scope="session")
def crossvault_184() -> Design:
    """The dry masonry cross vault of compas_assembly (4 springers on the ground)."""
    return planner.load_design(SHARED / "crossvault_184")


def courses(design: Design, decimals: int = 1) -> list[list[str]]:
    """The design's elements grouped by the height of their centre of mass, bottom first."""
    levels: dict[float, list[str]] = {}
    for e in design.elements:
        levels.setdefault(round(float(e.com_world[2]), decimals), []).append(e.id)
    return [levels[z] for z in sorted(levels)]


class Shapes:
    """The mesh helpers of this module, handed to tests by the ``shapes`` fixture."""

    box = staticmethod(box)
    voussoir = staticmethod(voussoir)
    arch = staticmethod(arch_meshes)
    courses = staticmethod(courses)


@pytest.fixture(scope="session")
def shapes() -> type[Shapes]:
    """Mesh builders: ``shapes.box(lo, hi)``, ``shapes.arch(n, r, t/r)``, ``shapes.courses``."""
    return Shapes
