"""Render a :class:`~reports.document.Document` as a typeset PDF with the HTML report's content.

Typeset with fpdf2 and pypdf (both pure Python, from PyPI: no system library, so ``pip
install`` alone gives the PDF): A4 pages with the title and the contents (with page numbers
and PDF bookmarks) on page 1, then the sections, each starting on the current page when its
heading and first lines fit there; paragraphs in DejaVu Sans (the font matplotlib ships, so
every character has a glyph); tables as real tables whose header repeats on every page they
span; figures as vector drawings, each kept with its caption; page numbers "page n of N".

fpdf2 lays out the text and leaves each figure's box empty; pypdf then places matplotlib's
own PDF of the figure (:mod:`reports.render`) in the box, scaled, as vector content with its
text kept as text. fpdf2 can also draw the SVG the HTML inlines, faithfully (clipping, text as
paths), but its SVG parser took about 3 s per figure here against 0.3 s for matplotlib's PDF.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import matplotlib
from fpdf import FPDF, FontFace
from pypdf import PdfReader, PdfWriter
from pypdf.generic import ArrayObject, DecodedStreamObject, DictionaryObject, FloatObject, NameObject

from ilcbase.artifacts import atomic_write

from .document import Document, Figure, Paragraph, Table
from .render import Drawing, render_figures

__all__ = ["PdfLayout", "write_pdf"]

_FONT = "dejavu"
_MARGIN = 16.0        # mm
_SECTION_ROOM = 45.0  # mm a section heading needs below it on a page, or the section starts a new page
_PT = 25.4 / 72.0     # mm per point
_NUMERIC = re.compile(r"^[-+]?[\d.,]+(e[-+]?\d+)?( ?%| ms| s)?$")


@dataclass(frozen=True)
class PdfLayout:
    """Where the content landed: total pages, per section anchor its first and last page, per
    figure key its page."""

    path: Path
    pages: int
    section_pages: dict[str, tuple[int, int]]
    figure_pages: dict[str, int]


def write_pdf(document: Document, path: str | Path, drawings: Mapping[str, Drawing] | None = None) -> PdfLayout:
    """Write the PDF report atomically and return its layout; ``drawings`` as from :func:`render_figures`."""
    path = Path(path)
    drawings = render_figures(document) if drawings is None else drawings
    pdf = _Pdf(document.title)
    pdf.title_page(document)
    numbers = document.numbers()
    ranges = {}
    for number, section in enumerate(document.sections, 1):
        first = pdf.heading(f"{number}. {section.title}")
        for block in section.blocks:
            if isinstance(block, Paragraph):
                pdf.paragraph(block.text)
            elif isinstance(block, Table):
                pdf.table_block(block, numbers[block.key])
            elif isinstance(block, Figure):
                pdf.figure(drawings[block.key], f"Figure {numbers[block.key]}: {block.caption}")
        ranges[section.anchor] = (first, pdf.page_no())
    pages = pdf.pages_count
    writer = _place_figures(bytes(pdf.output()), pdf.placed, pdf.h)
    writer.add_metadata({"/Title": document.title, "/Producer": "ilc-toolkit (fpdf2, pypdf)"})
    with atomic_write(path, "wb") as handle:
        writer.write(handle)
    return PdfLayout(path, pages, ranges, {drawing.key: page for page, _, _, _, drawing in pdf.placed})


def _place_figures(data: bytes, placed, page_height: float) -> PdfWriter:
    """The fpdf2 document with each figure's PDF drawn into its box (fpdf2 mm from the top-left,
    PDF points from the bottom-left).

    Each figure's page becomes a form XObject that the report's page draws scaled into the box
    (``cm`` then ``Do``): the figure's content is copied as it is, not parsed (merging the pages
    operator by operator was a third of the PDF's time).
    """
    writer = PdfWriter(clone_from=PdfReader(io.BytesIO(data)))
    for number, (page, x, y, width, drawing) in enumerate(placed):
        figure = PdfReader(io.BytesIO(drawing.pdf)).pages[0]
        box = figure.mediabox
        scale = width / _PT / float(box.width)
        bottom = (page_height - y) / _PT - scale * float(box.height)
        name = NameObject(f"/IlcFigure{number}")
        form = DecodedStreamObject()
        form.set_data(figure.get_contents().get_data())
        form.update({NameObject("/Type"): NameObject("/XObject"), NameObject("/Subtype"): NameObject("/Form"),
                     NameObject("/BBox"): ArrayObject(FloatObject(float(v)) for v in box),
                     NameObject("/Resources"): figure[NameObject("/Resources")].clone(writer)})
        target = writer.pages[page - 1]
        resources = target[NameObject("/Resources")].get_object()
        if NameObject("/XObject") not in resources:
            resources[NameObject("/XObject")] = DictionaryObject()
        resources[NameObject("/XObject")].get_object()[name] = writer._add_object(form.flate_encode())
        left, base = x / _PT - scale * float(box.left), bottom - scale * float(box.bottom)
        draw = DecodedStreamObject()
        draw.set_data(f"q {scale:.6f} 0 0 {scale:.6f} {left:.4f} {base:.4f} cm {name} Do Q".encode())
        contents = target[NameObject("/Contents")]
        parts = list(contents.get_object()) if isinstance(contents.get_object(), ArrayObject) else [contents]
        target[NameObject("/Contents")] = ArrayObject([*parts, writer._add_object(draw)])
    return writer


class _Pdf(FPDF):
    """A4 with the report's fonts, footer and block layout."""

    def __init__(self, title: str):
        super().__init__(orientation="portrait", unit="mm", format="A4")
        fonts = Path(matplotlib.get_data_path()) / "fonts" / "ttf"
        for style, file in (("", "DejaVuSans.ttf"), ("B", "DejaVuSans-Bold.ttf"), ("I", "DejaVuSans-Oblique.ttf")):
            self.add_font(_FONT, style, str(fonts / file))
        self.set_margins(_MARGIN, _MARGIN, _MARGIN)
        self.set_auto_page_break(True, margin=_MARGIN + 4)
        self.set_title(title)
        self.set_creator("ilc-toolkit")
        self.placed: list[tuple[int, float, float, float, Drawing]] = []   # page, x, y, width (mm), figure

    def footer(self):
        self.set_y(-_MARGIN)
        self.set_font(_FONT, "", 8)
        self.set_text_color(90)
        self.cell(0, 5, f"page {self.page_no()} of {{nb}}", align="C")
        self.set_text_color(0)

    def title_page(self, document: Document):
        self.add_page()
        self.set_font(_FONT, "B", 18)
        self.multi_cell(0, 8, document.title, align="L", new_x="LMARGIN", new_y="NEXT")
        self.ln(2)
        self.set_font(_FONT, "", 10)
        self.multi_cell(0, 5, document.subtitle, align="L", new_x="LMARGIN", new_y="NEXT")
        self.ln(6)
        self.set_font(_FONT, "B", 13)
        self.cell(0, 7, "Contents", new_x="LMARGIN", new_y="NEXT")
        self.insert_toc_placeholder(_contents, pages=1)

    def heading(self, text: str) -> int:
        """Start a section here if there is room for its heading and first lines, else on a new page."""
        if self.get_y() + _SECTION_ROOM > self.h - self.b_margin:
            self.add_page()
        else:
            self.ln(4)
        self.start_section(text)
        self.set_font(_FONT, "B", 14)
        self.multi_cell(0, 7, text, align="L", new_x="LMARGIN", new_y="NEXT")
        self.ln(1.5)
        return self.page_no()

    def paragraph(self, text: str):
        self.set_font(_FONT, "", 9.5)
        self.multi_cell(0, 4.6, text, align="L", new_x="LMARGIN", new_y="NEXT")
        self.ln(2)

    def table_block(self, table: Table, number: int):
        self.set_font(_FONT, "B", 9)
        caption = f"Table {number}: {table.caption}"
        # caption, header and two rows stay together
        if self.get_y() + 4.5 * (len(caption) // 95 + 1) + 20 > self.h - self.b_margin:
            self.add_page()
        self.multi_cell(0, 4.5, caption, align="L", new_x="LMARGIN", new_y="NEXT")
        self.ln(1)
        self.set_font(_FONT, "", 7.5)
        rows = (table.header,) + tuple(table.rows)
        align = tuple("RIGHT" if i and all(_NUMERIC.match(str(r[i])) for r in table.rows) else "LEFT"
                      for i in range(len(table.header)))
        widths = _column_widths(self, rows, self.epw, padding=0.8)
        with self.table(col_widths=widths, text_align=align, line_height=3.8, padding=0.8,
                        headings_style=FontFace(emphasis="BOLD", fill_color=(232, 232, 232)),
                        first_row_as_headings=True, width=self.epw) as grid:
            for row in rows:
                cells = grid.row()
                for cell in row:
                    cells.cell(str(cell))
        self.ln(3)

    def figure(self, drawing: Drawing, caption: str):
        width_pt, height_pt = _svg_size(drawing.svg)
        width = min(self.epw, width_pt * _PT)
        height = width * height_pt / width_pt
        room = self.h - self.b_margin - self.t_margin - 14
        if height > room:
            width, height = width * room / height, room
        self.set_font(_FONT, "I", 8.5)
        caption_height = 4.2 * (len(caption) // 105 + 1)
        if self.get_y() + height + caption_height + 2 > self.h - self.b_margin:
            self.add_page()
        x = self.l_margin + (self.epw - width) / 2
        self.placed.append((self.page_no(), x, self.get_y(), width, drawing))
        self.set_y(self.get_y() + height + 1)
        self.multi_cell(0, 4.2, caption, align="L", new_x="LMARGIN", new_y="NEXT")
        self.ln(3)


def _contents(pdf: _Pdf, outline) -> None:
    """The contents list: section titles with their first page, linked."""
    pdf.set_font(_FONT, "", 10)
    for entry in outline:
        pdf.set_x(pdf.l_margin)
        link = pdf.add_link(page=entry.page_number)
        title = entry.name if len(entry.name) <= 80 else entry.name[:77] + "..."
        pdf.cell(pdf.epw - 15, 6, title, link=link)
        pdf.cell(15, 6, str(entry.page_number), align="R", link=link, new_x="LMARGIN", new_y="NEXT")


def _column_widths(pdf: FPDF, rows, total: float, padding: float) -> tuple[float, ...]:
    """Column widths (mm) filling ``total``: every column at least as wide as its longest word,
    the room left shared in proportion to how much more each column's longest cell needs."""
    pad = 2 * padding + 0.6
    columns = range(len(rows[0]))

    def width(text, header):
        return pdf.get_string_width(text) * (1.08 if header else 1.0) + pad   # the header is bold

    minimum = [max(width(w, r == 0) for r, row in enumerate(rows) for w in (str(row[i]).split() or [""]))
               for i in columns]
    natural = [max(width(str(row[i]), r == 0) for r, row in enumerate(rows)) for i in columns]
    if sum(natural) <= total:
        return tuple(n * total / sum(natural) for n in natural)
    if sum(minimum) >= total:
        return tuple(m * total / sum(minimum) for m in minimum)
    need = [n - m for n, m in zip(natural, minimum)]
    return tuple(m + (total - sum(minimum)) * d / sum(need) for m, d in zip(minimum, need))


def _svg_size(svg: str) -> tuple[float, float]:
    """Width and height of a matplotlib SVG in points."""
    match = re.search(r'<svg[^>]*\bwidth="([\d.]+)pt"[^>]*\bheight="([\d.]+)pt"', svg)
    if match is None:
        raise ValueError("figure SVG without width and height in pt")
    return float(match[1]), float(match[2])
