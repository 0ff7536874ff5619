"""The plan report (paper Fig. 3–5, Table III for one plan): HTML and PDF from one template."""

from planner.report.render import ReportError as ReportError
from planner.report.render import pdf_from_html as pdf_from_html
from planner.report.render import render_html as render_html
from planner.report.render import render_pdf as render_pdf

__all__ = ["ReportError", "pdf_from_html", "render_html", "render_pdf"]
