"""The plan report: HTML and PDF of a real plan; the PDF's pages as PNG, its text and images."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from planner.design import Design
from planner.plan import Backtrack, Plan
from planner.report import pdf_from_html, render_html
from planner.report.facts import diagnoses, duration_words

POPPLER = all(shutil.which(t) for t in ("pdftoppm", "pdftotext", "pdfimages"))
needs_poppler = pytest.mark.skipif(not POPPLER, reason="poppler-utils is not installed")


def _run(*cmd: str) -> str:
    return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout


@pytest.fixture(scope="module")
def html(tower_plan: Plan, tower: Design) -> str:
    """The tower's report page."""
    return render_html(tower_plan, tower)


@pytest.fixture(scope="module")
def pdf(html: str, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tower's report as a PDF file."""
    path = tmp_path_factory.mktemp("report") / "tower.pdf"
    path.write_bytes(pdf_from_html(html))
    return path


@pytest.fixture(scope="module")
def troubled_html(troubled_plan: Plan, tower: Design) -> str:
    """The report of a plan with a part to shore and one not placed, with markup in a reason."""
    failures = [
        f.model_copy(update={"reason": f.reason + " <script>alert(1)</script>"})
        for f in troubled_plan.summary.failures
    ]
    summary = troubled_plan.summary.model_copy(update={"failures": failures})
    return render_html(troubled_plan.model_copy(update={"summary": summary}), tower)


def test_importing_the_report_does_not_load_weasyprint() -> None:
    out = _run(
        sys.executable,
        "-c",
        "import json, sys, planner.report; print(json.dumps(sorted(sys.modules)))",
    )
    assert not any(m.split(".")[0] == "weasyprint" for m in json.loads(out))


def test_html_is_one_page_with_every_part_and_pictures(html: str, tower_plan: Plan) -> None:
    assert html.startswith("<!doctype html>")
    for heading in ("Summary", "The structure as it grows", "The run", "The sequence"):
        assert heading in html
    for step in tower_plan.steps:
        assert f'<td class="part">{step.element}</td>' in html
    assert html.count('src="data:image/png;base64,') == 4  # the four stages
    assert html.count('src="data:image/svg+xml;base64,') == 4  # the charts
    assert 'src="http' not in html  # self-contained
    assert "Every placed part stands on its own" in html


@needs_poppler
def test_pdf_pages_show_text_and_pictures(pdf: Path) -> None:
    assert pdf.read_bytes().startswith(b"%PDF-")
    text = _run("pdftotext", "-layout", str(pdf), "-")
    for words in (
        "Construction plan: tower",
        "Parts placed",
        "4 of 4",
        "Table III",
        "The sequence",
        "Diagnoses",
        "crane",
        "mobile",
        "pick (crane)",
    ):
        assert words in text, words
    images = _run("pdfimages", "-list", str(pdf)).splitlines()[2:]
    assert len(images) >= 4  # the stage pictures are raster images
    _run("pdftoppm", "-r", "40", "-png", str(pdf), str(pdf.with_suffix("")))
    pages = sorted(pdf.parent.glob(f"{pdf.stem}-*.png"))
    assert len(pages) >= 3
    first = np.asarray(Image.open(pages[0]).convert("RGB"), dtype=float)
    # Not blank, and in colour: the parts coloured by order are on the first page.
    assert (first < 200).any(axis=2).mean() > 0.03
    saturation = first.max(axis=2) - first.min(axis=2)
    assert (saturation > 60).mean() > 0.005


def test_diagnoses_in_words(troubled_plan: Plan) -> None:
    found = diagnoses(troubled_plan)
    assert [(d.elements, d.kind) for d in found] == [
        (("c",), "needs support"),
        (("d",), "not placed"),
    ]
    assert "tips over its edge" in found[0].words and "Hold or shore c" in found[0].words
    assert "handover pose" in found[1].detail and "d was not placed" in found[1].words
    assert "pick, handover and place of d" in found[1].words and found[1].remedy


@needs_poppler
def test_troubles_read_in_the_pdf(troubled_html: str, tmp_path: Path) -> None:
    assert "<script>" not in troubled_html and "&lt;script&gt;" in troubled_html
    path = tmp_path / "troubled.pdf"
    path.write_bytes(pdf_from_html(troubled_html))
    text = _run("pdftotext", str(path), "-")
    assert "needs support" in text and "not placed" in text and "partial — 3 of 4 placed" in text


def test_an_empty_plan_still_reports(tower_plan: Plan, tower: Design) -> None:
    summary = tower_plan.summary.model_copy(update={"parts_placed": 0, "horizon": []})
    empty = tower_plan.model_copy(update={"steps": [], "summary": summary, "status": "partial"})
    html = render_html(empty, tower)
    assert "No part placed yet." in html
    assert html.count('src="data:image/png;base64,') == 1


@pytest.mark.parametrize(
    ("seconds", "words"), [(4.25, "4.2 s"), (42.0, "42 s"), (750.0, "12.5 min"), (11520, "3.20 h")]
)
def test_durations_in_words(seconds: float, words: str) -> None:
    assert duration_words(seconds) == words


def test_where_the_run_went_back_is_in_the_summary(tower_plan: Plan, tower: Design) -> None:
    back = Backtrack(keep=1, undone=2, elements=["c"], reason="no way in left")
    summary = tower_plan.summary.model_copy(update={"backtracks": [back]})
    html = render_html(tower_plan.model_copy(update={"summary": summary}), tower)
    assert "Went back" in html and "once, 2 steps undone, to place first c" in html
    assert "Went back" not in render_html(tower_plan, tower)


@pytest.fixture(scope="module")
def fenced(tmp_path_factory: pytest.TempPathFactory) -> tuple[Plan, Design]:
    """The real engine's plan of the frame whose lintel's place is fenced off: 2 of 3 placed."""
    from planner import load_design
    from planner.run import plan_design
    from tests.planner.conftest import write_frame

    design = load_design(write_frame(tmp_path_factory.mktemp("frame") / "frame", fenced=True))
    return plan_design(design, {"paths": False, "t_subgoal": 15}), design


def _title_block(html: str) -> str:
    import re

    cover = html.split('<section class="cover">', 1)[1].split('<div class="columns">', 1)[0]
    return " ".join(re.sub(r"<[^>]+>", " ", cover).split())


def test_the_title_block_says_partial_and_the_part_says_why(fenced: tuple[Plan, Design]) -> None:
    html = render_html(*fenced)
    title = _title_block(html)
    assert title.startswith("Construction plan: frame partial — 2 of 3 placed"), title
    assert "The plan is partial — 2 of 3 placed: 1 part is not placed" in title
    assert "still going" not in html and "succeeded" not in html and "incomplete" not in html
    assert "lintel was not placed: the place of lintel lies in the keep-out zone scaffold." in html
    assert "What you can change: Free its place" in html and "<details>" in html


def test_a_complete_plans_title_block_says_complete(tower_plan: Plan, tower: Design) -> None:
    title = _title_block(render_html(tower_plan, tower))
    assert title.startswith("Construction plan: tower complete — 4 of 4 placed"), title


@needs_poppler
@pytest.mark.slow
def test_the_pdf_title_block_reads_partial(fenced: tuple[Plan, Design], tmp_path: Path) -> None:
    path = tmp_path / "frame.pdf"
    path.write_bytes(pdf_from_html(render_html(*fenced)))
    first = " ".join(_run("pdftotext", "-f", "1", "-l", "1", str(path), "-").split())
    assert "partial — 2 of 3 placed" in first and "still going" not in first
    text = " ".join(_run("pdftotext", str(path), "-").split())
    assert "lintel was not placed" in text and "What you can change" in text
