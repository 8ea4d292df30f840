"""Render a :class:`~reports.document.Document` as one self-contained HTML file.

Figures are inlined as the SVG of :mod:`reports.render` (the same drawing the PDF uses), there
is no script and no external resource, so the file opens anywhere, offline, and can be mailed
as it is.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

from jinja2 import Environment, PackageLoader, select_autoescape

from ilcbase.artifacts import atomic_write

from .document import Document, Figure, Paragraph, Table
from .render import Drawing, render_figures

__all__ = ["render_html", "write_html"]

_environment = Environment(
    loader=PackageLoader("reports", "templates"),
    autoescape=select_autoescape(["html", "j2"]),
    trim_blocks=False,
    keep_trailing_newline=True,
)


def render_html(document: Document, drawings: Mapping[str, Drawing] | None = None) -> str:
    """The report as an HTML string; ``drawings`` are the drawn figures by key (drawn here if None)."""
    drawings = render_figures(document) if drawings is None else drawings
    numbers = document.numbers()
    sections = []
    for section in document.sections:
        blocks = []
        for block in section.blocks:
            if isinstance(block, Paragraph):
                blocks.append({"kind": "paragraph", "text": block.text})
            elif isinstance(block, Table):
                blocks.append({"kind": "table", "key": block.key, "caption": block.caption,
                               "number": numbers[block.key], "header": block.header, "rows": block.rows})
            elif isinstance(block, Figure):
                blocks.append({"kind": "figure", "key": block.key, "caption": block.caption,
                               "number": numbers[block.key], "svg": drawings[block.key].svg})
        sections.append({"title": section.title, "anchor": section.anchor, "blocks": blocks})
    template = _environment.get_template("report.html.j2")
    return template.render(doc={"title": document.title, "subtitle": document.subtitle, "sections": sections})


def write_html(document: Document, path: str | Path, drawings: Mapping[str, Drawing] | None = None) -> Path:
    """Write the HTML report atomically."""
    path = Path(path)
    text = render_html(document, drawings)
    with atomic_write(path) as handle:
        handle.write(text)
    return path
