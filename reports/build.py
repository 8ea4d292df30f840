"""Assemble the report of a case directory and write it as HTML and PDF.

The report follows the run: :data:`SECTIONS` is the ordered list of section builders, each a
function ``(case) -> list[Section]`` that reads the artifacts of the stages this
run configured (``reports.layout.Case``) and returns no section when its stages did not run.
A new stage's section is one more builder here: it reads its artifacts through ``Case`` (add
the artifact's file to ``layout._FILES``, or read ``case.outputs[stage]``), returns Sections of
Paragraphs, Tables and Figures whose plots are :class:`~reports.document.Plot` jobs, and the
HTML, the PDF, the contents and report.json follow.

Studies (``ilc study``) are not stages of a case: their directories are named explicitly
(``build_report(..., studies=[...])``, ``ilc report CASE_DIR --study DIR``) and each adds its
section (:func:`reports.study.study_section`) before the provenance.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from ilcbase.artifacts import read_artifact, write_artifact
from ilcbase.errors import ArtifactError

from .adaptive import adaptive_section
from .arm import arm_section
from .comparison import comparison_section
from .design import design_section
from .digital import digital_sections
from .document import Document
from .html import write_html
from .identification import identification_section, reduction_section
from .layout import Case
from .learning import learning_section
from .pdf import PdfLayout, write_pdf
from .performance import performance_section
from .render import drawn_figures
from .study import study_section
from .summary import provenance_section, summary_section

__all__ = ["ReportFiles", "SECTIONS", "build_document", "build_report"]


@dataclass(frozen=True)
class ReportFiles:
    """The written report: HTML path, PDF path, the PDF's layout, and ``index`` (report.json:
    sections with their PDF pages, figure and table ids) for tools and tests."""

    html: Path
    pdf: Path
    layout: PdfLayout
    index: Path


SECTIONS: tuple[Callable[[Case], list], ...] = (
    summary_section, comparison_section, identification_section, reduction_section, design_section,
    performance_section, digital_sections, learning_section, adaptive_section, arm_section, provenance_section,
)


def build_document(case_dir: str | Path, studies: Sequence[str | Path] = ()) -> Document:
    """The report of a case directory: what its run configured, from its artifacts alone, and the
    sections of the ``studies`` (directories holding an ``ilc study``'s ``study.json``)."""
    case = Case(Path(case_dir))
    if not case.root.is_dir():
        raise ArtifactError(f"report: case directory '{case.root}' not found")
    sections = [section for builder in SECTIONS for section in builder(case)]
    extra = _study_sections(studies)
    if extra:
        at = len(sections) - 1 if sections and sections[-1].anchor == "provenance" else len(sections)
        sections[at:at] = extra
    return Document(title=_title(case), subtitle=_subtitle(case), sections=tuple(sections))


def _study_sections(studies: Sequence[str | Path]) -> list:
    """One section per study directory, keyed ``study-<n>`` in the given order (names may repeat)."""
    sections = []
    for n, directory in enumerate(studies, start=1):
        path = Path(directory)
        path = path / "study.json" if path.is_dir() or path.suffix != ".json" else path
        if not path.is_file():
            raise ArtifactError(f"report: study '{directory}': no study.json there; expected the directory an "
                                "`ilc study` wrote (its --out, default out/study-<name>)")
        sections.append(study_section(read_artifact(path, "study").payload, key=f"study-{n}"))
    return sections


def _title(case: Case) -> str:
    return case.config["case"].get("title") or f"ilc-toolkit report of '{case.config['case']['name']}'"


# what the subtitle calls each link stage, in pipeline order
_LINK_STAGES = {"identify": "closed-loop identification", "reduce": "model reduction",
                "design": "robust ILC design by mu-synthesis", "export": "export", "simulate": "simulation"}


def _subtitle(case: Case) -> str:
    parts = []
    links = case.config.get("links") or {}
    ran = {stage for link in links.values() for stage in link.get("stages", _LINK_STAGES)}
    named = [text for stage, text in _LINK_STAGES.items() if stage in ran]
    if named:
        parts.append(", ".join(named[:-1]) + (" and " if len(named) > 1 else "") + named[-1])
    if case.config.get("arm", {}).get("enabled"):
        designs = " and ".join(case.config["arm"].get("designs", ()))
        parts.append(f"the 2-DOF arm as the rig: MIMO identification, {designs} design, export, robust ILC on the "
                     "nonlinear arm")
    text = (f"Case '{case.config['case']['name']}' ({case.config.get('source', '')}), directory '{case.root.name}': "
            + "; ".join(parts or ["no stages configured"]))
    if case.thesis:
        text += (", following the thesis \"Iterative Learning Control for Robot Manipulators\" chapter by chapter "
                 "(ch. 4 identification, ch. 5 robust ILC, ch. 6 adaptive ILC)")
    return text + "."


def build_report(case_dir: str | Path, html: str | Path | None = None, pdf: str | Path | None = None, *,
                 studies: Sequence[str | Path] = ()) -> ReportFiles:
    """Write ``report.html`` and ``report.pdf`` (default: in ``case_dir``); each figure is drawn once.
    ``studies``: directories of ``ilc study`` runs whose sections the report adds."""
    case_dir = Path(case_dir)
    document = build_document(case_dir, studies)
    # the PDF's text is typeset while the pool draws the figures (the PDF takes them in document order)
    with drawn_figures(document) as drawings:
        layout = write_pdf(document, pdf or case_dir / "report.pdf", drawings)
        html_path = write_html(document, html or case_dir / "report.html", drawings)
    numbers = document.numbers()
    index = write_artifact(Path(html_path).with_name("report.json"), "report", {
        "html": Path(html_path).name, "pdf": layout.path.name, "pages": layout.pages,
        "sections": [{"title": s.title, "anchor": s.anchor, "pages": list(layout.section_pages[s.anchor]),
                      "figures": [f.key for f in s.figures], "tables": [t.key for t in s.tables],
                      "figure_pages": {f.key: layout.figure_pages[f.key] for f in s.figures},
                      "numbers": {b.key: numbers[b.key] for b in (*s.figures, *s.tables)}}
                     for s in document.sections]})
    return ReportFiles(html_path, layout.path, layout, index)
