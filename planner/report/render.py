"""The plan report: one Jinja template (``report.html`` with ``report.css``) rendered to a
self-contained HTML page (pictures and charts as data URIs) and, with WeasyPrint, to PDF.

WeasyPrint loads Pango when it is imported, so it is imported only by :func:`render_pdf`.
"""

from __future__ import annotations

import base64
import logging
import time
from dataclasses import dataclass
from importlib import resources
from typing import Any

from planner.design import Design
from planner.export.colours import order_colours
from planner.export.timeline import plan_fleet
from planner.plan import Plan
from planner.report import plots
from planner.report.facts import facts
from planner.report.pictures import stages

log = logging.getLogger(__name__)


class ReportError(RuntimeError):
    """The report cannot be made (WeasyPrint or its system libraries are missing)."""


@dataclass(frozen=True)
class _Image:
    uri: str
    alt: str


def _uri(data: bytes | str, media: str) -> str:
    raw = data.encode() if isinstance(data, str) else data
    return f"data:{media};base64,{base64.b64encode(raw).decode('ascii')}"


def _ramp(n: int = 7) -> str:
    return ", ".join(
        f"rgb({int(255 * r)}, {int(255 * g)}, {int(255 * b)})" for r, g, b, _ in order_colours(n)
    )


def report_context(plan: Plan, design: Design) -> dict[str, Any]:
    """What the template is rendered with: facts, stage pictures, charts, styles."""
    fleet = plan_fleet(plan, design)
    pictures = [_Image(_uri(s.png, "image/png"), s.caption) for s in stages(plan, design)]
    charts = [
        _Image(_uri(plots.bound_plot(plan), "image/svg+xml"), "Time per bound"),
        _Image(_uri(plots.robustness_plot(plan), "image/svg+xml"), "RRT use and restarts"),
        _Image(_uri(plots.horizon_plot(plan), "image/svg+xml"), "Horizon length n_h"),
        _Image(_uri(plots.psi_plot(plan), "image/svg+xml"), "ψ along the sequence"),
    ]
    css = resources.files("planner.report").joinpath("report.css").read_text("utf-8")
    return {
        "f": facts(plan, design, fleet),
        "stages": pictures,
        "charts": charts,
        "ramp": _ramp(),
        "css": css,
    }


def render_html(plan: Plan, design: Design) -> str:
    """The report as one self-contained HTML page."""
    import jinja2

    t0 = time.perf_counter()
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("planner.report", "."),
        autoescape=jinja2.select_autoescape(["html"]),
        trim_blocks=True,
        lstrip_blocks=True,
        undefined=jinja2.StrictUndefined,
    )
    html = env.get_template("report.html").render(**report_context(plan, design))
    log.info("report of %s rendered to HTML in %.2f s", plan.design_name, time.perf_counter() - t0)
    return html


def render_pdf(plan: Plan, design: Design) -> bytes:
    """The report as PDF (A4), through WeasyPrint; :class:`ReportError` when it is missing."""
    return pdf_from_html(render_html(plan, design))


def pdf_from_html(html: str) -> bytes:
    """A report page from :func:`render_html` as PDF (A4); :class:`ReportError` when
    WeasyPrint or the libraries it loads are missing."""
    t0 = time.perf_counter()
    try:
        from weasyprint import HTML
    except (ImportError, OSError) as exc:  # OSError: Pango or HarfBuzz not installed
        raise ReportError(f"PDF reports need WeasyPrint and Pango: {exc}") from exc
    pdf: bytes = HTML(string=html).write_pdf()
    log.info("report rendered to PDF in %.2f s", time.perf_counter() - t0)
    return pdf
