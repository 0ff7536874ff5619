"""Recognising a design's format and loading it: the single entry of :func:`load_design`."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

from planner import constants as K
from planner.contact_config import CONTACT_OPTIONS, ContactConfig
from planner.design import Design
from planner.errors import DesignError, SchemaError, UnsupportedFormatError
from planner.formats.archive import Limits, content_hash, read_folder, read_zip
from planner.formats.build import build
from planner.formats.bundle import from_design_json, from_elements_json
from planner.formats.compas_json import from_compas, is_compas
from planner.formats.gltf import GLB_MAGIC, from_gltf
from planner.formats.ifc import IFC_MAGIC, from_ifc
from planner.formats.raw import RawDesign
from planner.formats.rhino import from_3dm

ZIP_MAGIC = b"PK\x03\x04"
RHINO_MAGIC = b"3D Geometry File Format"


@dataclass(frozen=True)
class LoadOptions:
    """How to read a design.

    Attributes:
        filename: the upload's file name, to recognise its format when given bytes.
        up_axis: ``auto`` (the file's declaration, else detected), or ``y`` / ``z`` to force.
        overlaps: ``file`` (what the file says), ``error`` or ``joints``.
        max_unpacked_bytes: cap on what an archive may unpack to.
        max_files: cap on the number of files in an archive.
        max_elements: cap on the number of elements.
        supports: ids of elements to mark as supports, beyond those the file marks.
        ground_z: ground height in metres, overriding the file's.
        contacts: where the contact graph comes from: ``geometry`` (found from the meshes), or
            ``file`` (the file's own contact list, elements.json ``contacts``, each pair's
            interfaces found from the meshes, at looser tolerances when the strict ones find
            none). Either way a file's list is compared with the geometry's.
        tolerances: the contact tolerances.
        friction: friction coefficient μ of dry joints, overriding the file's.
        material: material of the elements that name none, overriding the file's default.
        density: density (kg/m³) of the elements without their own mass or density.
        progress: called as ``progress(stage, done, total)`` during slow stages.
    """

    filename: str | None = None
    up_axis: Literal["auto", "y", "z"] = "auto"
    overlaps: Literal["file", "error", "joints"] = "file"
    max_unpacked_bytes: int = K.MAX_UNPACKED_BYTES
    max_files: int = K.MAX_ARCHIVE_FILES
    max_elements: int = 20_000
    supports: tuple[str, ...] = ()
    ground_z: float | None = None
    contacts: Literal["geometry", "file"] = "geometry"
    tolerances: ContactConfig = field(default_factory=ContactConfig)
    friction: float | None = None
    material: str | None = None
    density: float | None = None
    progress: Callable[[str, int, int], None] | None = None

    @classmethod
    def from_options(cls, **options: Any) -> LoadOptions:
        """Options from keyword arguments, where the contact tolerances may be given one by one
        (``overlap_tolerance=0.015``; None keeps the default) on top of ``tolerances``."""
        given = {k: options.pop(k) for k in CONTACT_OPTIONS if k in options}
        given = {k: v for k, v in given.items() if v is not None}
        if given:
            base = options.get("tolerances") or ContactConfig()
            try:
                options["tolerances"] = replace(base, **{k: float(v) for k, v in given.items()})
            except (TypeError, ValueError) as exc:
                raise SchemaError(
                    f"a contact tolerance is not valid: {exc}",
                    field=", ".join(sorted(given)),
                    code="tolerance-invalid",
                ) from exc
        if options.get("contacts", "geometry") not in ("geometry", "file"):
            raise SchemaError(
                f"contacts must be 'geometry' or 'file', not {options['contacts']!r}",
                field="contacts",
                code="contacts-source-unknown",
            )
        return cls(**options)


def _is_compas(data: bytes) -> bool:
    """Whether JSON bytes are a COMPAS assembly or model (their top-level ``dtype``)."""
    head = data[:4096]
    if b'"dtype"' not in head and b"'dtype'" not in head:
        return False
    try:
        return is_compas(json.loads(data))
    except (json.JSONDecodeError, UnicodeDecodeError):
        return False


def _from_files(files: dict[str, bytes], opts: LoadOptions) -> RawDesign:
    digest = content_hash(files)
    if "design.json" in files:
        return from_design_json(files, digest)
    if "elements.json" in files:
        return from_elements_json(files, digest)
    glbs = [n for n in files if n.lower().endswith(".glb") and "/" not in n]
    if len(glbs) == 1:
        return from_gltf(files[glbs[0]], digest, opts.up_axis)
    compas = [n for n in files if n.lower().endswith(".json") and "/" not in n]
    if len(compas) == 1 and _is_compas(files[compas[0]]):
        return from_compas(files[compas[0]], digest)
    raise UnsupportedFormatError(
        "the bundle has no design.json (nor elements.json, nor a single .glb or COMPAS "
        "assembly .json at its top level)",
        field="design.json",
        code="bundle-no-design",
    )


def read_raw(source: str | Path | bytes, opts: LoadOptions) -> RawDesign:
    """Recognise the format and read the design without checking its geometry."""
    limits = Limits(opts.max_unpacked_bytes, opts.max_files)
    name = opts.filename
    if isinstance(source, str | Path):
        path = Path(source)
        if path.is_dir():
            return _from_files(read_folder(path, limits), opts)
        if not path.exists():
            raise UnsupportedFormatError(f"no such file: {path}", field=str(path), code="no-file")
        name = name or path.name
        data = path.read_bytes()
    else:
        data = source
    digest = hashlib.sha256(data).hexdigest()
    suffix = (name or "").rsplit(".", 1)[-1].lower() if name and "." in name else ""
    if data[:4] == ZIP_MAGIC or suffix == "zip":
        return _from_files(read_zip(data, limits), opts)
    if data[:4] == GLB_MAGIC or suffix in ("glb", "gltf"):
        return from_gltf(data, digest, opts.up_axis)
    if data[: len(RHINO_MAGIC)] == RHINO_MAGIC or suffix == "3dm":
        return from_3dm(data, digest)
    if data.lstrip()[: len(IFC_MAGIC)] == IFC_MAGIC or suffix == "ifc":
        return from_ifc(data, digest)
    if suffix == "json" or data.lstrip()[:1] == b"{":
        if _is_compas(data):
            return from_compas(data, digest)
        return _from_files({"design.json": data}, opts)
    raise UnsupportedFormatError(
        f"{name or 'the upload'} is not a design we read: send a ZIP bundle (design.json + "
        "meshes), a GLB/glTF file, a Rhino .3dm file, an IFC file or a COMPAS assembly .json",
        field=name or "file",
    )


def _with_params(raw: RawDesign, opts: LoadOptions) -> RawDesign:
    """The design with the parameters the caller gave in place of the file's; what the caller
    gives is stated, not assumed."""
    stated = set(raw.stated)
    if opts.up_axis != "auto":
        raw = replace(raw, up_axis=opts.up_axis)
        stated.add("up_axis")
    if opts.ground_z is not None:
        scale = K.UNIT_SCALE[raw.units]
        raw = replace(raw, site=raw.site.model_copy(update={"ground_z": opts.ground_z / scale}))
    if opts.friction is not None:
        structure = raw.structure.model_copy(update={"friction": opts.friction})
        raw = replace(raw, structure=structure)
        stated.add("friction")
    if opts.material is not None:
        if opts.material.lower() not in K.MATERIAL_DENSITY and opts.density is None:
            raise SchemaError(
                f"material {opts.material!r} has no known density; give a density too (known: "
                f"{', '.join(sorted(K.MATERIAL_DENSITY))})",
                field="material",
                code="material-unknown",
            )
        raw = replace(raw, material=opts.material.lower())
        stated.add("material")
    if opts.density is not None:
        raw = replace(raw, density=opts.density)
        stated.add("density")
    return replace(raw, stated=frozenset(stated))


def load(source: str | Path | bytes, opts: LoadOptions) -> Design:
    """Read, convert and check a design."""
    raw = read_raw(source, opts)
    if len(raw.elements) > opts.max_elements:
        raise SchemaError(
            f"the design has {len(raw.elements)} elements, more than the limit of "
            f"{opts.max_elements}",
            field="elements",
            code="too-many-elements",
        )
    raw = _with_params(raw, opts)
    if opts.overlaps != "file":
        raw = replace(raw, overlaps=opts.overlaps)
    if opts.supports:
        ids = {e.id for e in raw.elements}
        for s in opts.supports:
            if s not in ids:
                raise SchemaError(
                    f"the element {s!r} to mark as a support is not in the design",
                    element=s,
                    field="supports",
                    code="support-unknown-element",
                )
        for e in raw.elements:
            e.support = e.support or e.id in opts.supports
    try:
        return build(
            raw, tolerances=opts.tolerances, contacts=opts.contacts, progress=opts.progress
        )
    except DesignError:
        raise
    except (ValueError, IndexError, RuntimeError) as exc:  # a geometry library gave up
        raise DesignError(f"the design could not be read ({type(exc).__name__}: {exc})") from exc
