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

#: Two elements' faces bear on each other when their fitted planes come this close (m)
#: somewhere on their overlap. Real exports are not clean: on a 399-block vault, faces that
#: should meet sat a few millimetres apart; 1 cm takes those, and the cross vault with every
#: voussoir turned by up to 1° and every vertex moved by up to 3 mm. No sample or real design
#: gains a pair at 3 cm, so the margin is on the safe side.
CONTACT_PLANE_TOLERANCE = 1e-2

#: ... and when their normals are antiparallel within this angle (rad), 6°: the real vault's
#: neighbouring faces were a few degrees apart, and a 3° turn of each of two elements puts
#: their faces up to 6° apart. No sample or real design gains a pair at 11°.
CONTACT_ANGLE_TOLERANCE = 0.105

#: A contact smaller than this (m²) is an edge or a corner touching, not a bearing face:
#: 1 cm² is far below any real joint yet above numerical slivers.
CONTACT_MIN_AREA = 1e-4

#: ... and so is one narrower than this (m; twice the area over the perimeter, a strip's
#: width): where elements meet along an edge, misplacement overlaps their faces in a strip;
#: the narrowest real joint here is a timber end face, 80 × 100 mm, 44 mm by this measure.
CONTACT_MIN_WIDTH = 1.5e-2

#: ... and so is one that covers less than this share of the smaller of the two faces: where
#: faces met edge to edge, the perturbed cross vault overlaps them in strips of 1-5 % of a
#: face, wider than the width above; real joints cover 37 % or more in every design here.
CONTACT_MIN_COVER = 0.1

#: Grid (m) of the contact polygons' overlay: snapping to it makes the intersection of
#: two coincident faces robust; a nanometre is far below every tolerance here.
CONTACT_GRID = 1e-9

#: Neighbours whose solids overlap up to this depth (m, the overlap's mean thickness) touch:
#: the overlap is an export's inaccuracy, and the contact carries its depth. The real vault's
#: seven overlapping pairs, all true contacts of its source, overlap by 5.3 to 10.3 mm; 12 mm
#: takes them and is less than the laps the timber frame leaves uncut (24 mm and more).
CONTACT_OVERLAP_TOLERANCE = 1.2e-2

#: Overlaps of elements in face contact are measured once their boxes overlap by this much
#: (m) on every axis; thinner, the depth is reported as 0: each measurement is a boolean of
#: two solids, and a millimetre is a tenth of the overlap tolerance.
CONTACT_DEPTH_RESOLUTION = 1e-3

#: Triangles of one element form one planar patch when their vertices lie within this distance
#: (m) of the patch's fitted plane: the pavilion's twisted side quads (1.2 mm off their plane)
#: stay one patch, while two faces at a kink of 3° across 30 cm (16 mm off) stay two.
PATCH_DISTANCE = 3e-3

#: ... and their normals within this angle (rad) of the patch's, 4°: the triangles of a
#: twisted quad turn by a degree or two; the distance above decides where a face ends.
PATCH_ANGLE = 0.07

#: A pair the file lists as a contact that the tolerances above find no interface for is tried
#: again with its plane distance and angle this many times looser (``contacts="file"``): the
#: file vouches for the pair, and the cross vault with its voussoirs turned by 3° opens a few
#: joints by 19 mm, found at 3 cm.
LISTED_CONTACT_LOOSENING = 3.0

#: Elements whose solids overlap deeper than this (m) interpenetrate in the collision world of
#: the planner (:class:`planner.config.SceneConfig`) and below the ground: 5 mm is more than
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

#: The touch rows of P_seq and P_pose keep every tool this far (m) inside the grasp tolerance
#: (``SceneConfig.grasp_tolerance``): the exact checks hold the paths to that tolerance on
#: the meshes, and a grasp right at it leaves P_full's linearised rows no room next to it.
GRASP_MARGIN = 5e-4
