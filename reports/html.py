"""Render a :class:`~reports.document.Document` as one self-contained HTML file.

Figures are inlined as SVG (text kept as text), there is no script and no external resource,
so the file opens anywhere, offline, and can be mailed as it is.
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib
from jinja2 import Environment, PackageLoader, select_autoescape

from ilcbase.artifacts import atomic_write

from .document import Document, Figure, Paragraph, Table

__all__ = ["render_html", "write_html", "figure_svg"]

_environment = Environment(
    loader=PackageLoader("reports", "templates"),
    autoescape=select_autoescape(["html", "j2"]),
    trim_blocks=False,
    keep_trailing_newline=True,
)


def figure_svg(figure, key: str) -> str:
    """The figure as an inline ``<svg>`` element.

    The hash salt is the figure's key so that the ids matplotlib puts inside the SVG are
    deterministic and distinct between the figures of one page.
    """
    buffer = io.StringIO()
    with matplotlib.rc_context({"svg.hashsalt": key, "svg.fonttype": "none"}):
        figure.savefig(buffer, format="svg")
    text = buffer.getvalue()
    return text[text.index("<svg"):]


def render_html(document: Document) -> str:
    """The report as an HTML string."""
    sections = []
    for section in document.sections:
        blocks, figures = [], 0
        for block in section.blocks:
            if isinstance(block, Paragraph):
                blocks.append({"kind": "paragraph", "text": block.text})
            elif isinstance(block, Table):
                blocks.append({"kind": "table", "key": block.key, "caption": block.caption,
                               "header": block.header, "rows": block.rows})
            elif isinstance(block, Figure):
                figures += 1
                blocks.append({"kind": "figure", "key": block.key, "caption": block.caption,
                               "number": figures, "svg": figure_svg(block.figure, block.key)})
        sections.append({"title": section.title, "anchor": section.anchor, "blocks": blocks})
    template = _environment.get_template("report.html.j2")
    return template.render(doc={"title": document.title, "subtitle": document.subtitle, "sections": sections})


def write_html(document: Document, path: str | Path) -> Path:
    """Write the HTML report atomically."""
    path = Path(path)
    text = render_html(document)
    with atomic_write(path) as handle:
        handle.write(text)
    return path
