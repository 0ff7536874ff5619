"""Deterministic sample designs: the BUGA-like pavilion, an arch, a wall, a dome, a vault.

Each generator is a pure function of its parameters (a frozen dataclass whose fields
document themselves) returning a :class:`GeneratedDesign`; :func:`write_bundle` writes it as
a byte-for-byte reproducible ``montage.design/1`` ZIP. ``python -m planner.samples``
regenerates the bundles and previews committed in ``samples/``.
"""

from planner.samples._bundle import bundle_bytes as bundle_bytes
from planner.samples._bundle import read_bundle as read_bundle
from planner.samples._bundle import write_bundle as write_bundle
from planner.samples._registry import SAMPLES as SAMPLES
from planner.samples._registry import generate as generate
from planner.samples._registry import generate_bundle as generate_bundle
from planner.samples._types import GeneratedDesign as GeneratedDesign
from planner.samples._types import ParameterDoc as ParameterDoc
from planner.samples._types import Sample as Sample
from planner.samples._types import SampleParameterError as SampleParameterError

__all__ = [
    "SAMPLES",
    "GeneratedDesign",
    "ParameterDoc",
    "Sample",
    "SampleParameterError",
    "bundle_bytes",
    "generate",
    "generate_bundle",
    "read_bundle",
    "write_bundle",
]
