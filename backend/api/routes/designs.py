"""``/api/designs``: upload, list, get, download, delete."""

from __future__ import annotations

import re
from typing import Annotated, Any

from fastapi import APIRouter, Form, Response, UploadFile, status
from fastapi.responses import Response as RawResponse
from pydantic import ValidationError

from backend.api.deps import AccountDep, DesignsDep, StateDep
from backend.errors import InvalidInputError, PayloadTooLargeError
from backend.schemas.common import IdPath, Limit, Offset, problem_responses
from backend.schemas.designs import DesignOptions, DesignPublic, DesignsPublic, DesignUploadForm
from backend.services.upload_checks import check_text, check_upload

router = APIRouter(prefix="/designs", tags=["designs"])

#: Bytes read from the upload at a time while counting against the size limit.
CHUNK = 1024 * 1024

_ID = re.compile(r"^[^\s,]{1,200}$")


def read_upload(file: UploadFile, limit: int) -> bytes:
    """The uploaded file's bytes, read in chunks and refused as soon as they pass ``limit``."""
    chunks: list[bytes] = []
    size = 0
    while chunk := file.file.read(CHUNK):
        size += len(chunk)
        if size > limit:
            raise PayloadTooLargeError(
                f"the upload is over the limit of {limit} bytes", limit=limit
            )
        chunks.append(chunk)
    return b"".join(chunks)


def _supports(text: str | None) -> list[str]:
    ids = [s.strip() for s in (text or "").split(",") if s.strip()]
    for s in ids:
        check_text(s, "supports", "the support id", element=s)
    bad = [s for s in ids if not _ID.match(s)]
    if bad:
        raise InvalidInputError(
            f"not an element id: {bad[0]!r}", code="supports-invalid", field="supports"
        )
    return ids


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=DesignPublic,
    responses=problem_responses(400, 401, 413, 415, 422),
    summary="Upload a design (bundle ZIP, glTF/GLB, Rhino 3DM, IFC or COMPAS assembly JSON)",
)
def upload_design(
    account: AccountDep,
    designs: DesignsDep,
    state: StateDep,
    response: Response,
    form: Annotated[DesignUploadForm, Form(media_type="multipart/form-data")],
) -> DesignPublic:
    """Load and validate the upload with the engine's loader and store it.

    Every design parameter (friction, material, density, supports, ground_z, up_axis,
    overlaps, contacts, the contact tolerances) is a form field of its own name. A design that
    does not load comes back as a problem naming the element and field.
    """
    data = read_upload(form.file, state.settings.max_upload_bytes)
    check_upload(data, form.file.filename, state.settings)
    if form.name is not None:
        check_text(form.name, "name", "the design name")
    options = upload_options(form)
    design = designs.upload(account, data, form.file.filename, options, name=form.name)
    response.headers["Location"] = f"/api/designs/{design.id}"
    return design


def upload_options(form: Any) -> DesignOptions:
    """The design parameters of an upload form (its supports comma-separated)."""
    values = {k: getattr(form, k) for k in DesignOptions.model_fields if k != "supports"}
    try:
        return DesignOptions(supports=_supports(form.supports), **values)
    except ValidationError as exc:  # a combination the form's own types let through
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"]) or "options"
        raise InvalidInputError(
            f"{where}: {err['msg']}", code="options-invalid", field=where
        ) from exc


@router.put(
    "/{design_id}/options",
    response_model=DesignPublic,
    responses=problem_responses(400, 401, 404, 409, 422),
    summary="Re-check a stored design with other design parameters",
)
def set_design_options(
    design_id: IdPath, options: DesignOptions, account: AccountDep, designs: DesignsDep
) -> DesignPublic:
    """Load the stored file again with these parameters and keep them with its new figures.

    The file is not sent again. A design that does not load with them is a problem naming the
    element and field, and the design keeps its parameters. Refused (409) once the design has
    jobs: their plans were made with the parameters it has.
    """
    return designs.recheck(account, design_id, options)


@router.get("", response_model=DesignsPublic, responses=problem_responses(401, 422))
def list_designs(
    account: AccountDep, designs: DesignsDep, offset: Offset = 0, limit: Limit = 50
) -> DesignsPublic:
    """The account's designs, newest first."""
    return designs.page(account, offset, limit)


@router.get("/{design_id}", response_model=DesignPublic, responses=problem_responses(401, 404, 422))
def get_design(design_id: IdPath, account: AccountDep, designs: DesignsDep) -> DesignPublic:
    """A design's figures: elements, supports, contact graph, warnings."""
    return designs.get(account, design_id)


@router.get(
    "/{design_id}/file",
    response_class=RawResponse,
    responses={
        200: {"content": {"application/octet-stream": {}}, "description": "The uploaded file."},
        **problem_responses(401, 404, 422),
    },
)
def download_design(design_id: IdPath, account: AccountDep, designs: DesignsDep) -> RawResponse:
    """The file as it was uploaded."""
    filename, data = designs.file(account, design_id)
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", filename) or "design"
    return RawResponse(
        data,
        media_type="application/octet-stream",
        headers={"Content-Disposition": f'attachment; filename="{safe}"'},
    )


@router.delete(
    "/{design_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    response_class=RawResponse,
    responses=problem_responses(401, 404, 409, 422),
)
def delete_design(design_id: IdPath, account: AccountDep, designs: DesignsDep) -> RawResponse:
    """Delete a design and its finished jobs; refused while one of its jobs is active."""
    designs.delete(account, design_id)
    return RawResponse(status_code=status.HTTP_204_NO_CONTENT)
