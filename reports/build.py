"""Assemble the report of a case directory and write it as HTML and PDF."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ilcbase.artifacts import write_artifact
from ilcbase.errors import ArtifactError

from .adaptive import adaptive_section
from .design import design_section, export_section
from .document import Document
from .html import write_html
from .identification import identification_section, reduction_section
from .layout import Case
from .learning import learning_section, monte_carlo_section
from .pdf import PdfLayout, write_pdf
from .performance import performance_section
from .summary import comparison_section, provenance_section

__all__ = ["ReportFiles", "build_document", "build_report"]


@dataclass(frozen=True)
class ReportFiles:
    """The written report: HTML path, PDF path, the PDF's layout, and ``index`` (report.json:
    sections with their PDF pages, figure and table ids) for tools and tests."""

    html: Path
    pdf: Path
    layout: PdfLayout
    index: Path


def build_document(case_dir: str | Path) -> Document:
    """The report of a case directory, following the thesis chapter by chapter.

    Reads only the artifacts under ``case_dir`` (see :mod:`reports.layout`).
    """
    case = Case(Path(case_dir))
    if not case.root.is_dir():
        raise ArtifactError(f"report: case directory '{case.root}' not found")
    links = case.links()
    if not links and case.document("pipeline") is None:
        raise ArtifactError(f"report: '{case.root}' holds no stage artifacts (expected link<n>/..., see `ilc run`)")
    sections = (
        comparison_section(case, links),
        identification_section(case, links),
        reduction_section(case, links),
        design_section(case, links),
        performance_section(case, links),
        export_section(case, links),
        learning_section(case, "link2"),
        monte_carlo_section(case, "link2"),
        adaptive_section(case),
        provenance_section(case),
    )
    return Document(
        title="Robust and adaptive ILC: from closed-loop data to a checked controller",
        subtitle=f"ilc-toolkit report of '{case.root.name}', following the thesis \"Iterative Learning Control for "
                 "Robot Manipulators\" chapter by chapter (ch. 4 identification, ch. 5 robust ILC, ch. 6 adaptive ILC).",
        sections=sections,
    )


def build_report(case_dir: str | Path, html: str | Path | None = None, pdf: str | Path | None = None) -> ReportFiles:
    """Write ``report.html`` and ``report.pdf`` (default: in ``case_dir``)."""
    case_dir = Path(case_dir)
    document = build_document(case_dir)
    html_path = write_html(document, html or case_dir / "report.html")
    layout = write_pdf(document, pdf or case_dir / "report.pdf")
    index = write_artifact(Path(html_path).with_name("report.json"), "report", {
        "html": Path(html_path).name, "pdf": layout.path.name, "pages": layout.pages,
        "sections": [{"title": s.title, "anchor": s.anchor, "pages": list(layout.section_pages[s.anchor]),
                      "figures": [f.key for f in s.figures], "tables": [t.key for t in s.tables]}
                     for s in document.sections]})
    return ReportFiles(html_path, layout.path, layout, index)
