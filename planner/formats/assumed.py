"""What the loader chose where a design file is silent: the design's ``assumed`` list.

A default that changes the statics (μ, the material and so the weight, the ground, the up
axis) is never silent: each one the file (or the caller, :mod:`planner.formats.params`) left
out is listed, with the value taken and why, so ``montage validate``, the API and the upload
page show it and the user can set it.
"""

from __future__ import annotations

from collections import Counter

from planner import constants as K
from planner.design import Assumed
from planner.formats.raw import RawDesign


def assumptions(raw: RawDesign, ground_z: float) -> tuple[Assumed, ...]:
    """The parameters of ``raw`` that the loader chose; the ground it took is at ``ground_z``
    (m)."""
    out: list[Assumed] = []
    by_default = [
        r for r in raw.elements if r.mass is None and r.density is None and raw.density is None
    ]
    # The material only picks a density: with a density given, it decides nothing.
    no_material = [r for r in by_default if r.material is None]
    if "material" not in raw.stated and no_material:
        why = raw.material_reason or "the file names no material"
        out.append(
            Assumed(
                "material",
                raw.material,
                f"{why}; {len(no_material)} of {len(raw.elements)} elements are taken as "
                f"{raw.material} (set the material, or a density)",
            )
        )
    materials = Counter(r.material or raw.material for r in by_default)
    for material, count in sorted(materials.items()):
        density = K.MATERIAL_DENSITY.get(material)
        if density is None:
            continue  # the builder refuses it, naming the element
        out.append(
            Assumed(
                "density",
                density,
                f"{count} element(s) of {material} have no mass or density: {density:g} kg/m³, "
                f"the table's value for {material}",
            )
        )
    if "friction" not in raw.stated:
        out.append(
            Assumed(
                "friction",
                raw.structure.friction,
                f"the file gives no friction coefficient: μ = {raw.structure.friction:g}",
            )
        )
    if raw.site.ground_z is None:
        out.append(
            Assumed(
                "ground_z",
                round(ground_z, 4),
                f"the file gives no ground height: the design's lowest point, z = {ground_z:.3f} m",
            )
        )
    if "up_axis" not in raw.stated:
        out.append(
            Assumed(
                "up_axis",
                raw.up_axis,
                f"the file does not declare its up axis: +{raw.up_axis.upper()} is taken as up",
            )
        )
    return tuple(out)
