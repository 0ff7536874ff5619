"""The registry of sample generators, and writing a sample's bundle."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from planner.samples._bundle import write_bundle
from planner.samples._types import GeneratedDesign, Sample
from planner.samples.arch import ArchParams, build_arch
from planner.samples.dome import DomeParams, build_dome
from planner.samples.pavilion import PavilionParams, build_pavilion
from planner.samples.vault import VaultParams, build_vault
from planner.samples.wall import WallParams, build_wall

#: Every generator by name; ``SAMPLES[name](**options)`` builds a :class:`GeneratedDesign`.
SAMPLES: dict[str, Sample] = {
    s.name: s
    for s in (
        Sample(
            "pavilion",
            "BUGA-like timber shell of 376 unique hollow cassettes on three feet (paper §V-A)",
            PavilionParams,
            build_pavilion,
        ),
        Sample(
            "arch",
            "semicircular dry-stone arch of voussoirs on two springers",
            ArchParams,
            build_arch,
        ),
        Sample("wall", "straight dry-stone wall in running bond", WallParams, build_wall),
        Sample(
            "dome", "hemispherical dry-stone dome with an oculus, in rings", DomeParams, build_dome
        ),
        Sample(
            "vault", "semicircular dry-stone barrel vault in running bond", VaultParams, build_vault
        ),
    )
}


def generate(name: str, **options: Any) -> GeneratedDesign:
    """Generate sample ``name`` with keyword options.

    Raises ``KeyError`` for an unknown name, ``TypeError`` for an unknown or mistyped option,
    and :class:`~planner.samples.SampleParameterError` for a value out of range.
    """
    return SAMPLES[name](**options)


def generate_bundle(name: str, path: str | Path, **options: Any) -> GeneratedDesign:
    """Generate sample ``name`` and write it as a deterministic bundle ZIP at ``path``."""
    design = generate(name, **options)
    write_bundle(path, design.spec, design.meshes)
    return design
