"""The robots (paper §V-B, Fig. 2) as data: robot files, pinocchio models, coal shapes, CasADi FK.

A robot file (``montage.robots/1``, :mod:`planner.robots.schema`) describes a fleet; its sizes
may refer to the design (:class:`DesignRef`), so the default fleet (``default_fleet.yaml``,
a crane and a mobile robot) reaches every target and the stock area of the design it builds.
"""

from planner.robots.extent import DesignExtent as DesignExtent
from planner.robots.fleet import Fleet as Fleet
from planner.robots.fleet import Robot as Robot
from planner.robots.fleet import RobotFileError as RobotFileError
from planner.robots.fleet import default_fleet_spec as default_fleet_spec
from planner.robots.fleet import load_fleet as load_fleet
from planner.robots.fleet import parse_fleet as parse_fleet
from planner.robots.fleet import resolve_fleet as resolve_fleet
from planner.robots.reach import Reach as Reach
from planner.robots.reach import reach_of as reach_of
from planner.robots.reach import unreachable as unreachable
from planner.robots.schema import DesignRef as DesignRef
from planner.robots.schema import FleetSpec as FleetSpec
from planner.robots.schema import fleet_json_schema as fleet_json_schema
from planner.robots.shapes import Shape as Shape

__all__ = [
    "DesignExtent",
    "DesignRef",
    "Fleet",
    "FleetSpec",
    "Reach",
    "Robot",
    "RobotFileError",
    "Shape",
    "default_fleet_spec",
    "fleet_json_schema",
    "load_fleet",
    "parse_fleet",
    "reach_of",
    "resolve_fleet",
    "unreachable",
]
