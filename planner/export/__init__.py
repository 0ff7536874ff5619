"""Exports of a plan: the sequence as CSV and the whole construction as an animated glTF."""

from planner.export.gltf import construction_gltf as construction_gltf
from planner.export.gltf import gltf_bytes as gltf_bytes
from planner.export.gltf import write_gltf as write_gltf
from planner.export.sequence import CSV_COLUMNS as CSV_COLUMNS
from planner.export.sequence import sequence_csv as sequence_csv
from planner.export.sequence import sequence_row as sequence_row
from planner.export.timeline import plan_fleet as plan_fleet
from planner.export.timeline import total_duration as total_duration

__all__ = [
    "CSV_COLUMNS",
    "construction_gltf",
    "gltf_bytes",
    "plan_fleet",
    "sequence_csv",
    "sequence_row",
    "total_duration",
    "write_gltf",
]
