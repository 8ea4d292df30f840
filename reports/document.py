"""The report as data: sections of paragraphs, tables and figures.

Builders turn artifacts into a :class:`Document`; renderers (:mod:`reports.html`,
:mod:`reports.pdf`) turn a document into files. Keeping the two apart is what lets the HTML
and the PDF carry the same content, and lets tests inspect a report without parsing it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Union

from matplotlib.figure import Figure as MplFigure

__all__ = ["Paragraph", "Table", "Figure", "Section", "Document", "slug"]


def slug(text: str) -> str:
    """An HTML id from a title: lower case, words joined by '-'."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


@dataclass(frozen=True)
class Paragraph:
    """A paragraph of plain text (no markup)."""

    text: str


@dataclass(frozen=True)
class Table:
    """A table of already formatted cells.

    Attributes
    ----------
    caption : str
    header : tuple of str
    rows : tuple of tuple of str
    key : str
        Identifier used in the HTML (``id``) and by tests.
    """

    caption: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    key: str = ""

    def __post_init__(self):
        width = len(self.header)
        for number, row in enumerate(self.rows):
            if len(row) != width:
                raise ValueError(f"table '{self.caption}': row {number} has {len(row)} cells, header has {width}")


@dataclass(frozen=True)
class Figure:
    """A matplotlib figure with its caption; ``key`` is its HTML id."""

    caption: str
    figure: MplFigure
    key: str


Block = Union[Paragraph, Table, Figure]


@dataclass(frozen=True)
class Section:
    """A numbered section of the report."""

    title: str
    blocks: tuple[Block, ...]
    key: str = ""

    @property
    def anchor(self) -> str:
        return self.key or slug(self.title)

    @property
    def figures(self) -> tuple[Figure, ...]:
        return tuple(b for b in self.blocks if isinstance(b, Figure))

    @property
    def tables(self) -> tuple[Table, ...]:
        return tuple(b for b in self.blocks if isinstance(b, Table))


@dataclass(frozen=True)
class Document:
    """A whole report: title, subtitle, sections in order."""

    title: str
    subtitle: str
    sections: tuple[Section, ...] = field(default_factory=tuple)

    def __post_init__(self):
        seen: set[str] = set()
        for section in self.sections:
            for key in [section.anchor] + [b.key for b in section.blocks if getattr(b, "key", "")]:
                if key in seen:
                    raise ValueError(f"report '{self.title}': id '{key}' is used twice")
                seen.add(key)
