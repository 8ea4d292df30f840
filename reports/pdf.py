"""Render a :class:`~reports.document.Document` as a PDF with the HTML report's content.

A4 pages laid out top to bottom: a title page with the contents and page numbers, then each
section starting on a new page, with its paragraphs, tables (monospaced grid) and figures
(embedded as 150 dpi images, so every page has the same size). Only matplotlib is needed.
"""

from __future__ import annotations

import io
import textwrap
from dataclasses import dataclass
from pathlib import Path

import matplotlib.image
from matplotlib.backends.backend_pdf import PdfPages
from matplotlib.figure import Figure as MplFigure

from ilcbase.artifacts import atomic_write

from .document import Document, Figure, Paragraph, Table

__all__ = ["PdfLayout", "write_pdf"]

_PAGE = (8.27, 11.69)  # A4, inches
_MARGIN = 0.75
_WIDTH = _PAGE[0] - 2 * _MARGIN
_LINE = 0.19  # inches per 10 pt text line
_DPI = 150


@dataclass(frozen=True)
class PdfLayout:
    """Where the content landed: total pages and, per section anchor, its first and last page."""

    path: Path
    pages: int
    section_pages: dict[str, tuple[int, int]]


def write_pdf(document: Document, path: str | Path) -> PdfLayout:
    """Write the PDF report atomically and return its layout."""
    path = Path(path)
    pages, section_pages = _layout(document)
    with atomic_write(path, "wb") as handle, PdfPages(handle, metadata={"Title": document.title}) as pdf:
        for ops in pages:
            figure = MplFigure(figsize=_PAGE)
            for op in ops:
                op(figure)
            pdf.savefig(figure)
    return PdfLayout(path, len(pages), section_pages)


class _Flow:
    """Places blocks on pages, opening a new page when the next one does not fit."""

    def __init__(self):
        self.pages: list[list] = []
        self.y = 0.0

    def new_page(self):
        self.pages.append([])
        self.y = _PAGE[1] - _MARGIN

    def need(self, height: float):
        if self.y - height < _MARGIN:
            self.new_page()

    def text(self, text: str, size: float = 10, weight: str = "normal", family: str = "sans-serif", gap: float = 0):
        height = _LINE * size / 10
        self.need(height)
        x, y = _MARGIN / _PAGE[0], self.y / _PAGE[1]
        self.pages[-1].append(lambda f, t=text, x=x, y=y: f.text(x, y, t, size=size, weight=weight,
                                                                family=family, va="top"))
        self.y -= height + gap

    def image(self, png: bytes, width_in: float, height_in: float):
        self.need(height_in)
        rect = (_MARGIN / _PAGE[0], (self.y - height_in) / _PAGE[1], width_in / _PAGE[0], height_in / _PAGE[1])

        def draw(f, rect=rect, png=png):
            ax = f.add_axes(rect)
            ax.imshow(matplotlib.image.imread(io.BytesIO(png), format="png"))
            ax.set_axis_off()

        self.pages[-1].append(draw)
        self.y -= height_in + 0.1


def _layout(document: Document):
    flow = _Flow()
    body_start = 2  # the title page is page 1
    ranges: dict[str, tuple[int, int]] = {}
    for number, section in enumerate(document.sections, 1):
        flow.new_page()
        first = len(flow.pages)
        flow.text(f"{number}. {section.title}", size=15, weight="bold", gap=0.1)
        figure_number = 0
        for block in section.blocks:
            if isinstance(block, Paragraph):
                _paragraph(flow, block.text)
            elif isinstance(block, Table):
                _table(flow, block)
            elif isinstance(block, Figure):
                figure_number += 1
                _figure(flow, block, f"Figure {number}.{figure_number}: {block.caption}")
        ranges[section.anchor] = (first + body_start - 1, len(flow.pages) + body_start - 1)
    title = _title_page(document, ranges)
    return [title] + flow.pages, ranges


def _title_page(document: Document, ranges):
    flow = _Flow()
    flow.new_page()
    flow.text(document.title, size=18, weight="bold", gap=0.05)
    for line in textwrap.wrap(document.subtitle, 90):
        flow.text(line, size=10)
    flow.y -= 0.3
    flow.text("Contents", size=13, weight="bold", gap=0.05)
    for number, section in enumerate(document.sections, 1):
        first = ranges[section.anchor][0]
        flow.text(f"{number:>2}. {section.title:<70.70} {first:>4}", size=10, family="monospace")
    return flow.pages[0]


def _paragraph(flow: _Flow, text: str):
    for line in textwrap.wrap(text, 100):
        flow.text(line, size=10)
    flow.y -= 0.08


def _table(flow: _Flow, table: Table):
    """A monospaced grid; columns wider than the page allows are wrapped, never shrunk to illegibility."""
    size = 7.5
    widths = _column_widths(table, max_chars=int(_WIDTH * 72 / (0.6 * size)))
    for line in textwrap.wrap(table.caption, 100):
        flow.text(line, size=10, weight="bold")
    for index, row in enumerate((table.header,) + tuple(table.rows)):
        cells = [textwrap.wrap(str(c), w) or [""] for c, w in zip(row, widths)]
        for k in range(max(len(c) for c in cells)):
            parts = [(c[k] if k < len(c) else "") for c in cells]
            text = " | ".join(p.ljust(w) for p, w in zip(parts, widths))
            flow.text(text, size=size, family="monospace", weight="bold" if index == 0 else "normal")
    flow.y -= 0.12


def _column_widths(table: Table, max_chars: int) -> list[int]:
    """Natural column widths, the widest capped until the row fits ``max_chars``."""
    widths = [max(len(str(row[i])) for row in (table.header,) + tuple(table.rows)) for i in range(len(table.header))]
    budget = max_chars - 3 * (len(widths) - 1)
    while sum(widths) > budget and max(widths) > 8:
        widest = widths.index(max(widths))
        widths[widest] -= 1
    return widths


def _figure(flow: _Flow, block: Figure, caption: str):
    buffer = io.BytesIO()
    block.figure.savefig(buffer, format="png", dpi=_DPI)
    png = buffer.getvalue()
    height_px, width_px = matplotlib.image.imread(io.BytesIO(png), format="png").shape[:2]
    width = min(_WIDTH, width_px / _DPI)
    height = width * height_px / width_px
    max_height = _PAGE[1] - 2 * _MARGIN - 0.6
    if height > max_height:
        width, height = width * max_height / height, max_height
    flow.need(height + 0.4)
    flow.image(png, width, height)
    for line in textwrap.wrap(caption, 100):
        flow.text(line, size=9)
    flow.y -= 0.1
