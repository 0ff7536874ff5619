"""Contact detection on real data: the shared designs against their own contact lists, clean
and perturbed (copies made here), the timber frame's typed joints, and the samples' graphs."""

from __future__ import annotations

import collections
import functools
import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from helpers import REPO, SHARED_DESIGNS

from planner import Design, load_design
from planner.errors import InterpenetrationError

Pair = tuple[str, str]


@functools.cache
def listed(name: str) -> frozenset[Pair]:
    """The pairs (a < b) of a shared design's own contact list."""
    doc = json.loads((SHARED_DESIGNS / name / "elements.json").read_text())
    out = set()
    for c in doc["contacts"]:
        a, b = (c["a"], c["b"]) if "a" in c else c["elements"]
        out.add((min(a, b), max(a, b)))
    return frozenset(out)


def pairs(design: Design) -> set[Pair]:
    return {(c.a, c.b) for c in design.contacts}


def _rotation(rng: np.random.Generator, max_angle: float) -> np.ndarray:
    """A rotation by an angle drawn uniformly up to ``max_angle`` (rad) about a random axis."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    angle = max_angle * rng.uniform()
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def perturbed(tmp: Path, name: str, seed: int, degrees: float, noise: float = 3e-3) -> Path:
    """A copy of a shared design (elements.json layout) in which every element's mesh is turned
    by up to ``degrees`` about its vertices' centroid and then every vertex moved by up to
    ``noise`` (m) in a random direction: faces that should meet sit apart and turned."""
    rng = np.random.default_rng(seed)
    root = tmp / f"{name}-{seed}-{degrees}"
    shutil.copytree(SHARED_DESIGNS / name, root)
    (root / "design.glb").unlink()
    doc = json.loads((root / "elements.json").read_text())
    for e in doc["elements"]:
        path = root / e["mesh"]
        lines = path.read_text().splitlines()
        V = np.array([[float(x) for x in ln.split()[1:4]] for ln in lines if ln.startswith("v ")])
        c = V.mean(axis=0)
        V = (V - c) @ _rotation(rng, np.radians(degrees)).T + c
        step = rng.normal(size=V.shape)
        step *= noise * rng.uniform(size=(len(V), 1)) / np.linalg.norm(step, axis=1, keepdims=True)
        V += step
        rest = [ln for ln in lines if not ln.startswith("v ")]
        path.write_text("\n".join([f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in V] + rest) + "\n")
    return root


@pytest.mark.parametrize("name", ["wall_52", "crossvault_184"])
def test_the_geometry_gives_the_files_own_contact_list(name: str) -> None:
    design = load_design(SHARED_DESIGNS / name)
    assert pairs(design) == listed(name)
    assert design.contact_list is not None and design.contact_list.agrees
    assert not [w for w in design.warnings if "contact" in w]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_cross_vault_turned_by_a_degree_keeps_its_contacts(tmp_path: Path, seed: int) -> None:
    """Every voussoir turned by up to 1° and every vertex moved by up to 3 mm: at the default
    tolerances the graph is still the file's list, and the overlaps are reported."""
    design = load_design(perturbed(tmp_path, "crossvault_184", seed, 1.0))
    assert pairs(design) == listed("crossvault_184")
    assert max(c.depth for c in design.contacts) > 3e-3
    assert design.summary()["overlaps"][0]["depth_mm"] > 3


@pytest.mark.parametrize("seed", [0, 1])
def test_the_cross_vault_turned_by_three_degrees_keeps_its_contacts(
    tmp_path: Path, seed: int
) -> None:
    """Every voussoir turned by up to 3°: a 1 m voussoir's ends move by 26 mm, so joints open
    by up to 2 cm and neighbours overlap by up to 3 cm — more than any export we have seen.
    With the plane and overlap tolerances opened to match (keyword arguments of the loader),
    the graph is the file's list."""
    design = load_design(
        perturbed(tmp_path, "crossvault_184", seed, 3.0),
        plane_tolerance=0.02,
        overlap_tolerance=0.04,
    )
    assert pairs(design) == listed("crossvault_184")


def test_three_degrees_at_the_default_tolerances_is_an_interpenetration(tmp_path: Path) -> None:
    """At the default tolerances the same copy is refused, every overlapping pair named."""
    with pytest.raises(InterpenetrationError) as err:
        load_design(perturbed(tmp_path, "crossvault_184", 0, 3.0))
    found = err.value.pairs
    assert len(found) > 5 and all(p.depth > 0.012 for p in found)
    assert all((p.a, p.b) in listed("crossvault_184") for p in found)  # true contacts, all
    text = str(err.value)
    assert all(f"{p.a!r} and {p.b!r} by {p.depth * 1e3:.1f} mm" in text for p in found)


def test_the_files_list_recovers_the_joints_three_degrees_open(tmp_path: Path) -> None:
    """With the file's list as the graph, the joints the 1 cm plane tolerance misses on the
    3° copy are found at the looser tolerance."""
    design = load_design(
        perturbed(tmp_path, "crossvault_184", 0, 3.0), contacts="file", overlap_tolerance=0.04
    )
    assert pairs(design) == listed("crossvault_184")
    check = design.contact_list
    assert check is not None and check.used == "file" and check.loosened and not check.left_out


def test_the_timber_frames_joints_are_its_overlaps_and_mitre_faces() -> None:
    """The timber frame's 256 typed joints, from geometry alone (the GLB has no list, and no
    declared joints): the 28 L-mitres that the meshes cut are face contacts; the joinery of
    the crossing laps, the T-butts and 4 mitres is not cut, so those beams overlap, by 24 to
    74 mm. Overlaps are refused unless they are joints; declared as such, the graph is the
    list exactly."""
    doc = json.loads((SHARED_DESIGNS / "timber_reciprocal_144" / "elements.json").read_text())
    types = {tuple(sorted(c["elements"])): c["joint_type"] for c in doc["contacts"]}
    src = SHARED_DESIGNS / "timber_reciprocal_144" / "design.glb"
    with pytest.raises(InterpenetrationError) as err:
        load_design(src, supports=("b068", "b082"))
    assert len(err.value.pairs) == 228 and min(p.depth for p in err.value.pairs) > 0.024
    design = load_design(src, supports=("b068", "b082"), overlaps="joints")
    assert pairs(design) == set(types)
    kinds = collections.Counter((types[(c.a, c.b)], c.kind) for c in design.contacts)
    assert kinds == {
        ("XLapJoint", "joint"): 196,
        ("TButtJoint", "joint"): 28,
        ("LMiterJoint", "face"): 28,
        ("LMiterJoint", "joint"): 4,
    }
    folder = load_design(SHARED_DESIGNS / "timber_reciprocal_144", supports=("b068", "b082"))
    assert folder.contact_list is not None and folder.contact_list.agrees


#: The samples' contact graphs as the triangle-to-triangle detector of 452faaf gives them
#: (``bench/contacts.py``): pairs, elements on the ground, and a digest of both.
SAMPLE_GRAPHS = {
    "wall-40": (95, 4, "3aae2767a237d510"),
    "arch-15": (14, 2, "fdc81fec98b480ed"),
    "vault-49": (120, 10, "4b0e6353d1bdee3d"),
    "dome-120": (220, 20, "a52b2694ad7185e6"),
    "pavilion-376": (1006, 14, "3f8aa5a55b698811"),
}


@pytest.mark.parametrize("name", sorted(SAMPLE_GRAPHS))
def test_the_samples_keep_their_contact_graphs(name: str) -> None:
    design = load_design(REPO / "samples" / f"{name}.zip")
    keys = sorted(f"{c.a}|{c.b}" for c in design.contacts)
    ground = sorted(c.a for c in design.ground_contacts)
    digest = hashlib.sha256(("\n".join(keys) + "\n#\n" + "\n".join(ground)).encode()).hexdigest()
    assert (len(keys), len(ground), digest[:16]) == SAMPLE_GRAPHS[name]
    # Every sample is clean: faces meet exactly, nothing overlaps.
    assert all(c.depth < 1e-4 and abs(i.gap) < 1e-6 for c in design.contacts for i in c.interfaces)
