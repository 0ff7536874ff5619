"""The contact detector (planner/contacts.py) on geometry where floating-point overlay fails."""

from __future__ import annotations

import pytest


def test_equal_faces_whose_vertices_differ_by_rounding_touch() -> None:
    """Two voussoirs of the vault's first course share a face whose vertices differ by 1e-17 m
    (cos and sin of the ring angle): the floating overlay of GEOS 3.14 found no overlap there,
    and the pair was missing from the contact graph; its mirror image at the last course was not."""
    from helpers import REPO

    from planner import load_design

    design = load_design(REPO / "samples" / "vault-49.zip")
    area = {frozenset((c.a, c.b)): sum(i.area for i in c.interfaces) for c in design.contacts}
    first, last = frozenset(("k00-b02", "k00-b03")), frozenset(("k08-b02", "k08-b03"))
    assert first in area and last in area
    assert area[first] == pytest.approx(area[last], rel=1e-9)
    assert area[first] == pytest.approx(0.2005, abs=1e-4)
    # The vault is symmetric course for course: the first and the last have the same contacts.
    degree = {e.id: 0 for e in design.elements}
    for c in design.contacts:
        degree[c.a] += 1
        degree[c.b] += 1
    assert [degree[f"k00-b{i:02d}"] for i in range(5)] == [
        degree[f"k08-b{i:02d}"] for i in range(5)
    ]
