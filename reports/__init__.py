"""Figures, HTML and PDF reports built from stage artifacts."""

from .build import ReportFiles, build_document, build_report
from .document import Document, Figure, Paragraph, Plot, Section, Table
from .html import render_html, write_html
from .pdf import PdfLayout, write_pdf
from .render import Drawing, render_figure, render_figures

__all__ = [
    "build_document",
    "build_report",
    "ReportFiles",
    "Document",
    "Section",
    "Paragraph",
    "Table",
    "Figure",
    "Plot",
    "render_figures",
    "render_figure",
    "Drawing",
    "render_html",
    "write_html",
    "write_pdf",
    "PdfLayout",
]
