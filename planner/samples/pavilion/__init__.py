"""The BUGA-like segmented timber shell (paper §V-A)."""

from planner.samples.pavilion._generate import PavilionParams as PavilionParams
from planner.samples.pavilion._generate import build_pavilion as build_pavilion

__all__ = ["PavilionParams", "build_pavilion"]
