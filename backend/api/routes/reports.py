"""``/api/jobs/{id}/report.html``, ``/report.pdf`` and ``/plan.gltf``: a job's plan as a report
and as an animated glTF of the construction (partial while the job runs).

The plan comes from the plan service (the same document as ``/plan``), the design from the
design service's stored upload, loaded with the options it was uploaded with; the planner's
report and export modules turn them into the download. Rendering is CPU work for seconds, so
one download is rendered at a time, and the last few are kept: the same plan state asked for
again (a page reloaded, the schema fuzzer) is answered from memory.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Annotated

from fastapi import APIRouter, Depends
from fastapi.responses import HTMLResponse, Response

import planner
from backend.api.deps import AccountDep, DesignsDep, JobsDep, PlansDep, StateDep
from backend.errors import ServiceError
from backend.schemas.common import IdPath, problem_responses
from planner.plan import Plan

router = APIRouter(prefix="/jobs/{job_id}", tags=["reports"])

#: Rendered downloads kept in memory, by plan state and kind (a PDF is a few MB at most).
CACHE_ENTRIES = 8


class ReportUnavailableError(ServiceError):
    """This installation cannot render the report (WeasyPrint or Pango is missing)."""

    status, code, title = 503, "report-unavailable", "Report unavailable"


class _Renders:
    """One render at a time (matplotlib's style context is process-wide), the last few kept."""

    def __init__(self, size: int) -> None:
        self.size = size
        self.lock = threading.RLock()
        self.done: OrderedDict[tuple[str, str], bytes] = OrderedDict()

    def get(self, key: tuple[str, str], make: Callable[[], bytes]) -> bytes:
        with self.lock:
            if key in self.done:
                self.done.move_to_end(key)
                return self.done[key]
            data = make()
            self.done[key] = data
            while len(self.done) > self.size:
                self.done.popitem(last=False)
            return data


_renders = _Renders(CACHE_ENTRIES)


def _renderer(
    job_id: IdPath,
    account: AccountDep,
    state: StateDep,
    jobs: JobsDep,
    designs: DesignsDep,
    plans: PlansDep,
) -> Callable[[str], bytes]:
    """The dependency of the download routes: ``render(kind)`` gives the download ``kind``
    (html, pdf, gltf) of the job's plan as it stands, rendered once for each plan state."""
    document = plans.document(account, job_id)
    job = jobs.get(account, job_id)
    options = designs.get(account, job.design_id).options
    state_key = hashlib.sha256(document.encode() + options.model_dump_json().encode()).hexdigest()

    def inputs() -> tuple[Plan, planner.Design]:
        return Plan.from_json(document), designs.engine_design(account, job.design_id)

    def html() -> bytes:
        from planner.report import render_html

        return render_html(*inputs()).encode("utf-8")

    def pdf() -> bytes:
        from planner.report import ReportError, pdf_from_html

        page = _renders.get((state_key, "html"), html).decode("utf-8")
        try:
            return pdf_from_html(page)
        except ReportError as exc:
            raise ReportUnavailableError(str(exc)) from exc

    def gltf() -> bytes:
        from planner.export import gltf_bytes

        return gltf_bytes(*inputs(), binary=False)

    makers = {"html": html, "pdf": pdf, "gltf": gltf}
    return lambda kind: _renders.get((state_key, kind), makers[kind])


RenderDep = Annotated[Callable[[str], bytes], Depends(_renderer)]


def _attachment(body: bytes, media_type: str, filename: str) -> Response:
    """A download saved as ``filename``."""
    return Response(
        body,
        media_type=media_type,
        headers={"Content-Disposition": f'attachment; filename="{filename}"'},
    )


@router.get(
    "/report.html",
    response_class=HTMLResponse,
    responses={
        200: {"content": {"text/html": {}}, "description": "The report as one HTML page."},
        **problem_responses(401, 404, 409, 422),
    },
)
def get_report_html(render: RenderDep) -> HTMLResponse:
    """The plan's report as a self-contained HTML page: summary, pictures of the structure
    at four stages, the run's charts, the sequence and the diagnoses."""
    return HTMLResponse(render("html"), media_type="text/html; charset=utf-8")


@router.get(
    "/report.pdf",
    response_class=Response,
    responses={
        200: {"content": {"application/pdf": {}}, "description": "The report as A4 PDF."},
        **problem_responses(401, 404, 409, 422, 503),
    },
)
def get_report_pdf(job_id: IdPath, render: RenderDep) -> Response:
    """The plan's report as PDF (A4)."""
    return _attachment(render("pdf"), "application/pdf", f"plan-{job_id}-report.pdf")


@router.get(
    "/plan.gltf",
    response_class=Response,
    responses={
        200: {
            "content": {"model/gltf+json": {}},
            "description": "The construction as glTF 2.0 with one animation (embedded buffer).",
        },
        **problem_responses(401, 404, 409, 422),
    },
)
def get_plan_gltf(job_id: IdPath, render: RenderDep) -> Response:
    """The whole construction as an animated glTF: every element and robot shape a node, one
    animation as long as the plan, parts moving from the stock area through the crane and the
    mobile robot to their targets."""
    return _attachment(render("gltf"), "model/gltf+json", f"plan-{job_id}.gltf")
