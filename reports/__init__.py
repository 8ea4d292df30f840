"""Figures, HTML and PDF reports built from stage artifacts."""

from .document import Document, Figure, Paragraph, Section, Table
from .html import render_html, write_html
from .pdf import PdfLayout, write_pdf

__all__ = [
    "Document",
    "Section",
    "Paragraph",
    "Table",
    "Figure",
    "render_html",
    "write_html",
    "write_pdf",
    "PdfLayout",
]
