"""Montage's planning engine: designs, robots, bounds, search and plans (no web imports)."""

from planner.design import GROUND as GROUND
from planner.design import Contact as Contact
from planner.design import Design as Design
from planner.design import Element as Element
from planner.design import Interface as Interface
from planner.design import Site as Site
from planner.design import load_design as load_design
from planner.errors import DesignError as DesignError

__all__ = [
    "GROUND",
    "Contact",
    "Design",
    "DesignError",
    "Element",
    "Interface",
    "Site",
    "load_design",
]
