"""Named constants of the planner, each with the reason for its value."""

from __future__ import annotations

#: Densities in kg/m³ of the materials a design may name. Timber is the default because
#: the paper's pavilion is a timber shell; the value is spruce glulam (GL24h, EN 14080: 420–450).
MATERIAL_DENSITY: dict[str, float] = {
    "timber": 450.0,
    "wood": 450.0,
    "clt": 470.0,
    "stone": 2500.0,  # sandstone / limestone masonry blocks
    "brick": 1900.0,  # fired clay bricks
    "concrete": 2400.0,  # unreinforced
    "steel": 7850.0,
    "aluminium": 2700.0,
}
DEFAULT_MATERIAL = "timber"

#: Metres per file unit.
UNIT_SCALE: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}

#: Two faces are one contact when their planes are this close (m). Exported CAD geometry
#: is usually exact to 1e-6 m; 2 mm absorbs rounding in mm-unit exports and timber tolerances.
CONTACT_PLANE_TOLERANCE = 2e-3

#: ... and when their normals are antiparallel within this angle (rad), about 2°.
CONTACT_ANGLE_TOLERANCE = 0.035

#: A contact smaller than this (m²) is an edge or a corner touching, not a bearing face:
#: 1 cm² is far below any real joint yet above numerical slivers.
CONTACT_MIN_AREA = 1e-4

#: Grid (m) of the contact polygons' overlay: snapping to it makes the intersection of
#: two coincident faces robust; a nanometre is far below every tolerance here.
CONTACT_GRID = 1e-9

#: Elements whose solids overlap deeper than this (m) interpenetrate: 5 mm is more than
#: fabrication tolerance and less than any lap or notch a designer would leave unmodelled.
PENETRATION_TOLERANCE = 5e-3

#: An element is further than this multiple of the design's own radius from its centre:
#: a mistyped coordinate (mm read as m) typically lands 1000× away.
SITE_RADIUS_FACTOR = 20.0

#: An upload unpacks to at most this many bytes, and holds at most this many files.
MAX_UNPACKED_BYTES = 512 * 1024 * 1024
MAX_ARCHIVE_FILES = 20_000

#: A mesh whose volume is below this (m³), or whose thinnest extent is below this (m),
#: is degenerate: flat sheets and lines cannot be placed or carry load.
MIN_ELEMENT_VOLUME = 1e-9
MIN_ELEMENT_THICKNESS = 1e-4
