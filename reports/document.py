"""The report as data: sections of paragraphs, tables and figures.

Builders turn artifacts into a :class:`Document`; renderers (:mod:`reports.html`,
:mod:`reports.pdf`) turn a document into files. Keeping the two apart is what lets the HTML
and the PDF carry the same content, and lets tests inspect a report without parsing it.

A figure is a :class:`Plot`, a job (a builder of :mod:`reports.figures` and its arguments,
all picklable), not a drawn figure: :func:`reports.render.render_figures` draws each job once,
to SVG, and both renderers use that SVG, so the jobs can be drawn in other processes.
Figures and tables are numbered through the whole report (Figure 7, Table 3), a form that
cannot be mistaken for the thesis's chapter-numbered figures ("cf. thesis fig. 5.18").
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Union

__all__ = ["Paragraph", "Table", "Plot", "Figure", "Section", "Document", "slug"]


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


@dataclass(frozen=True, eq=False)
class Plot:
    """A figure to draw: ``builder(*args, **kwargs)`` returns a matplotlib figure.

    ``builder`` is a module-level function (e.g. :func:`reports.figures.bode_figure`) and the
    arguments plain data, so a plot can be sent to another process and drawn there.
    """

    builder: Callable[..., Any]
    args: tuple = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)

    def draw(self):
        return self.builder(*self.args, **self.kwargs)


@dataclass(frozen=True)
class Figure:
    """A plot with its caption; ``key`` is its HTML id and the name of its drawing."""

    caption: str
    plot: Plot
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
        for section in self.sections:
            for block in section.blocks:
                if isinstance(block, (Figure, Table)) and not block.key:
                    raise ValueError(f"report '{self.title}': {type(block).__name__.lower()} "
                                     f"'{block.caption}' has no key")

    @property
    def figures(self) -> tuple[Figure, ...]:
        return tuple(f for s in self.sections for f in s.figures)

    def numbers(self) -> dict[str, int]:
        """Figure and table numbers through the report, by key (figures and tables counted apart)."""
        numbers: dict[str, int] = {}
        for kind in (Figure, Table):
            blocks = [b for s in self.sections for b in s.blocks if isinstance(b, kind)]
            numbers.update({b.key: n for n, b in enumerate(blocks, 1)})
        return numbers
