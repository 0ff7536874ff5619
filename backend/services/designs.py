"""Designs: upload (load and validate with the engine's loader), list, get, download, delete."""

from __future__ import annotations

import logging
import threading
from pathlib import PurePath
from typing import Any

from sqlalchemy import delete, func, select

import planner
from backend.errors import ConflictError, DesignRejectedError, PayloadTooLargeError
from backend.schemas.designs import DesignFigures, DesignOptions, DesignPublic, DesignsPublic
from backend.services import owned
from backend.settings import Settings
from backend.store import Store
from backend.store.models import ACTIVE, Design, DesignFile, Job, JobEvent, Plan, PlanStep

log = logging.getLogger(__name__)


def clean_filename(filename: str | None) -> str:
    """The upload's base name (no folders, at most 255 characters); ``upload`` when none."""
    name = PurePath((filename or "").replace("\\", "/")).name.strip()
    return (name or "upload")[-255:]


def load_options(options: DesignOptions, settings: Settings, filename: str) -> dict[str, Any]:
    """Keyword arguments of ``planner.load_design`` for a stored design and the limits."""
    return {
        "filename": filename,
        **options.load_options(),
        "max_unpacked_bytes": settings.max_unpacked_bytes,
        "max_files": settings.max_files,
        "max_elements": settings.max_elements,
    }


def _public(row: Design) -> DesignPublic:
    return DesignPublic(
        id=row.id,
        name=row.name,
        filename=row.filename,
        format=row.source_format,
        content_hash=row.content_hash,
        size_bytes=row.size_bytes,
        elements=row.elements,
        options=DesignOptions.model_validate(row.options),
        summary=DesignFigures.model_validate(row.summary),
        created_at=row.created_at,
    )


class DesignService:
    """Stored designs of an account."""

    def __init__(self, store: Store, settings: Settings) -> None:
        self.store = store
        self.settings = settings
        # Loading computes contacts with mesh booleans: a few at a time keep the API responsive.
        self._validations = threading.BoundedSemaphore(settings.max_concurrent_validations)

    def upload(
        self,
        account_id: int,
        data: bytes,
        filename: str | None,
        options: DesignOptions,
        name: str | None = None,
    ) -> DesignPublic:
        """Load and check ``data`` with the engine's loader and store it, or raise a problem."""
        if len(data) > self.settings.max_upload_bytes:
            raise PayloadTooLargeError(
                f"the upload has {len(data)} bytes; the limit is {self.settings.max_upload_bytes}",
                limit=self.settings.max_upload_bytes,
            )
        filename = clean_filename(filename)
        with self._validations:
            try:
                design = planner.load_design(data, **load_options(options, self.settings, filename))
            except planner.DesignError as exc:
                log.info("upload %r rejected: %s", filename, exc)
                raise DesignRejectedError(exc) from exc
        summary = design.summary()
        row = Design(
            account_id=account_id,
            name=(name or summary.get("name") or PurePath(filename).stem)[:200],
            filename=filename,
            source_format=str(summary.get("format", "")),
            content_hash=design.content_hash,
            size_bytes=len(data),
            elements=len(design.elements),
            options=options.model_dump(mode="json"),
            summary=summary,
        )
        with self.store.write() as s:
            s.add(row)
            s.flush()
            s.add(DesignFile(design_id=row.id, data=data))
        log.info("design %d stored: %s, %d elements", row.id, row.name, row.elements)
        return _public(row)

    def recheck(self, account_id: int, design_id: int, options: DesignOptions) -> DesignPublic:
        """Load a stored design's file again with other parameters and keep them with its
        figures; a design that does not load with them keeps its own (the problem says why).
        Refused once the design has jobs, whose plans were made with the parameters it has."""
        filename, data = self.file(account_id, design_id)
        with self.store.read() as s:
            jobs = s.scalar(select(func.count()).where(Job.design_id == design_id)) or 0
        if jobs:
            raise ConflictError(
                f"design {design_id} has {jobs} job(s) planned with its parameters; upload the "
                "file again to plan it with others",
                code="design-in-use",
            )
        with self._validations:
            try:
                design = planner.load_design(data, **load_options(options, self.settings, filename))
            except planner.DesignError as exc:
                log.info("design %d re-check rejected: %s", design_id, exc)
                raise DesignRejectedError(exc) from exc
        with self.store.write() as s:
            row = owned(s, Design, design_id, account_id)
            row.options = options.model_dump(mode="json")
            row.summary = design.summary()
            row.elements = len(design.elements)
            s.flush()
            return _public(row)

    def page(self, account_id: int, offset: int = 0, limit: int = 50) -> DesignsPublic:
        """A page of the account's designs, newest first."""
        with self.store.read() as s:
            count = s.scalar(select(func.count()).where(Design.account_id == account_id)) or 0
            rows = s.scalars(
                select(Design)
                .where(Design.account_id == account_id)
                .order_by(Design.id.desc())
                .offset(offset)
                .limit(limit)
            ).all()
            return DesignsPublic(data=[_public(r) for r in rows], count=count)

    def get(self, account_id: int, design_id: int) -> DesignPublic:
        """One design."""
        with self.store.read() as s:
            return _public(owned(s, Design, design_id, account_id))

    def engine_design(self, account_id: int, design_id: int) -> planner.Design:
        """A stored design as the engine loads it (seconds for a big design: one of the
        bounded validations); a design that no longer loads is a conflict, in words."""
        options = self.get(account_id, design_id).options
        filename, data = self.file(account_id, design_id)
        with self._validations:
            try:
                return planner.load_design(data, **load_options(options, self.settings, filename))
            except planner.DesignError as exc:
                raise ConflictError(
                    f"design {design_id} no longer loads: {exc}", code="design-unloadable"
                ) from exc

    def element_ids(self, account_id: int, design_id: int) -> list[str]:
        """The ids of a stored design's elements, as the engine loads it."""
        return [e.id for e in self.engine_design(account_id, design_id).elements]

    def find_upload(self, account_id: int, filename: str, data: bytes) -> DesignPublic | None:
        """The account's newest design uploaded from these very bytes under this name, if any."""
        with self.store.read() as s:
            candidates = s.scalars(
                select(Design)
                .where(
                    Design.account_id == account_id,
                    Design.filename == clean_filename(filename),
                    Design.size_bytes == len(data),
                )
                .order_by(Design.id.desc())
            ).all()
            for row in candidates:
                stored = s.scalar(select(DesignFile.data).where(DesignFile.design_id == row.id))
                if stored == data:
                    return _public(row)
        return None

    def file(self, account_id: int, design_id: int) -> tuple[str, bytes]:
        """The uploaded file's name and bytes."""
        with self.store.read() as s:
            row = owned(s, Design, design_id, account_id)
            data = s.scalar(select(DesignFile.data).where(DesignFile.design_id == design_id))
            return row.filename, data or b""

    def delete(self, account_id: int, design_id: int) -> None:
        """Delete a design with its jobs, events, steps and plans; refused while a job runs."""
        with self.store.write() as s:
            owned(s, Design, design_id, account_id)
            jobs = select(Job.id).where(Job.design_id == design_id)
            active = s.scalar(
                select(func.count()).where(Job.design_id == design_id, Job.status.in_(ACTIVE))
            )
            if active:
                raise ConflictError(
                    f"design {design_id} has {active} queued or running job(s); cancel them first",
                    code="design-in-use",
                )
            for model in (JobEvent, PlanStep, Plan):
                s.execute(delete(model).where(model.job_id.in_(jobs)))
            s.execute(delete(Job).where(Job.design_id == design_id))
            s.execute(delete(DesignFile).where(DesignFile.design_id == design_id))
            s.execute(delete(Design).where(Design.id == design_id))
