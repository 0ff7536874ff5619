"""The export tests read the report tests' small real plan (the tower, planned once per
session in each folder: a few tenths of a second)."""

from tests.planner.report.conftest import tower, tower_dir, tower_plan

__all__ = ["tower", "tower_dir", "tower_plan"]
