"""Drawing the report's figures: each :class:`~reports.document.Plot` drawn once, saved once per format.

A plot is drawn (its artists built and laid out) once and saved as SVG for the HTML, with the
text as paths (no font is needed to show it) and ids prefixed by the figure's key (many
figures sit inline in one page), and as PDF for the PDF report: matplotlib's own vector
output, placed on the page as it is (:mod:`reports.pdf`), with its text kept as text. No
figure goes through a bitmap. Plots are independent jobs: :func:`render_figures` takes any
``map`` (``map``, or a process pool's ``map`` where figures are many).
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from typing import Callable, Iterable

import matplotlib

from .document import Document, Plot

__all__ = ["Drawing", "render_figure", "render_figures", "FORMATS"]

FORMATS = ("svg", "pdf")
_ID = re.compile(r'(\bid=")([^"]+)(")')
_REFERENCE = re.compile(r'((?:xlink:)?href="#|url\(#)([^")]+)')
_RC = {"svg.fonttype": "path", "pdf.fonttype": 42, "svg.hashsalt": None}


@dataclass(frozen=True)
class Drawing:
    """One figure in every format the report needs: ``svg`` (text) and ``pdf`` (bytes, one page)."""

    key: str
    svg: str
    pdf: bytes


def render_figure(plot: Plot, key: str) -> Drawing:
    """Draw ``plot`` once and save it as SVG and PDF."""
    figure = plot.draw()
    with matplotlib.rc_context({**_RC, "svg.hashsalt": key}):
        text = io.StringIO()
        figure.savefig(text, format="svg", metadata={"Date": None})
        # the layout is computed by the first save; the second reuses it
        figure.set_layout_engine("none")
        data = io.BytesIO()
        figure.savefig(data, format="pdf", metadata={"CreationDate": None})
    return Drawing(key, _inline_svg(text.getvalue(), key), data.getvalue())


def _inline_svg(text: str, key: str) -> str:
    """A standalone ``<svg>`` element: no XML prolog or metadata, ids unique to the figure."""
    text = text[text.index("<svg"):]
    text = re.sub(r"<metadata>.*?</metadata>\s*", "", text, flags=re.S)
    prefix = re.sub(r"\W", "_", key)
    text = _ID.sub(lambda m: f"{m[1]}{prefix}_{m[2]}{m[3]}", text)
    return _REFERENCE.sub(lambda m: f"{m[1]}{prefix}_{m[2]}", text)


def _job(item: tuple[str, Plot]) -> Drawing:
    key, plot = item
    return render_figure(plot, key)


def render_figures(document: Document, map: Callable[..., Iterable] = map) -> dict[str, Drawing]:
    """Every figure of ``document`` drawn, by key; ``map`` runs the jobs (e.g. ``pool.map``)."""
    return {d.key: d for d in map(_job, [(f.key, f.plot) for f in document.figures])}
