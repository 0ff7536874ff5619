"""A file's own contact list (elements.json ``contacts``) against the contacts from geometry.

The geometry's graph is the default; the comparison lists the pairs where the two disagree
(``montage validate`` and a warning on the design). With ``contacts="file"`` the file's list
is the graph: each listed pair gets its interfaces from the meshes, at the design's
tolerances or, when those find none, at looser ones (the file vouches for the pair).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from planner.contacts import Geometry, pair_contact
from planner.design import Contact, ContactListCheck, JointModel
from planner.errors import SchemaError
from planner.formats.raw import ListedContact

Pair = tuple[str, str]


def _pairs(listed: list[ListedContact], ids: set[str]) -> set[Pair]:
    """The listed pairs, each as (a, b) with a < b; a :class:`SchemaError` for a bad entry."""
    out = set()
    for c in listed:
        for end in (c.a, c.b):
            if end not in ids:
                raise SchemaError(
                    f"the contact names element {end!r}, which the design does not have",
                    element=end,
                    field=c.field,
                    code="contact-unknown-element",
                )
        if c.a == c.b:
            raise SchemaError(
                "the contact names the same element twice",
                element=c.a,
                field=c.field,
                code="contact-self",
            )
        out.add((min(c.a, c.b), max(c.a, c.b)))
    return out


def _some(pairs: tuple[Pair, ...], limit: int = 5) -> str:
    shown = ", ".join(f"{a!r}–{b!r}" for a, b in pairs[:limit])
    return shown + (f" and {len(pairs) - limit} more" if len(pairs) > limit else "")


def reconcile(
    geo: Geometry,
    contacts: tuple[Contact, ...],
    listed: list[ListedContact],
    *,
    use_file: bool,
    joints: Mapping[frozenset[str], tuple[str, JointModel | None]],
    overlaps_are_joints: bool,
    default_model: JointModel,
) -> tuple[tuple[Contact, ...], ContactListCheck, list[str]]:
    """The contact graph (the geometry's, or the file's with ``use_file``), the comparison of
    the two, and warnings in words for where they disagree."""
    index = {e.id: i for i, e in enumerate(geo.elements)}
    in_file = _pairs(listed, set(index))
    in_geometry = {(c.a, c.b) for c in contacts}
    only_file = tuple(sorted(in_file - in_geometry))
    only_geometry = tuple(sorted(in_geometry - in_file))
    warnings = []
    if not use_file:
        check = ContactListCheck(len(in_file), len(in_geometry), only_file, only_geometry)
        if not check.agrees:
            warnings.append(
                f"the file lists {len(in_file)} contacts and the geometry finds "
                f"{len(in_geometry)}: {len(only_file)} listed pairs not found"
                + (f" ({_some(only_file)})" if only_file else "")
                + f", {len(only_geometry)} found pairs not listed"
                + (f" ({_some(only_geometry)})" if only_geometry else "")
                + '; load with contacts="file" to use the file\'s list'
            )
        return contacts, check, warnings
    boxes = np.stack([e.aabb_world for e in geo.elements])
    loose = geo.config.loosened()
    graph = [c for c in contacts if (c.a, c.b) in in_file]
    loosened, left_out = [], []
    for a, b in only_file:
        found = pair_contact(
            geo,
            index[a],
            index[b],
            boxes,
            declared=joints.get(frozenset((a, b))),
            overlaps_are_joints=overlaps_are_joints,
            default_model=default_model,
            config=loose,
        )
        if isinstance(found, Contact):
            graph.append(found)
            loosened.append((a, b))
        else:
            left_out.append((a, b))
    check = ContactListCheck(
        len(in_file),
        len(in_geometry),
        only_file,
        only_geometry,
        used="file",
        loosened=tuple(loosened),
        left_out=tuple(left_out),
    )
    if loosened:
        warnings.append(
            f"{len(loosened)} pairs of the file's contact list were found only at looser "
            f"tolerances (×{geo.config.listed_loosening:g}): {_some(check.loosened)}"
        )
    if left_out:
        warnings.append(
            f"{len(left_out)} pairs of the file's contact list have no interface in the "
            f"meshes and are left out of the contact graph: {_some(check.left_out)}"
        )
    if only_geometry:
        warnings.append(
            f"{len(only_geometry)} pairs in contact in the meshes are not in the file's "
            f"contact list and are left out of the graph: {_some(only_geometry)}"
        )
    return tuple(sorted(graph, key=lambda c: (c.a, c.b))), check, warnings
