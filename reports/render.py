"""Drawing the report's figures: each :class:`~reports.document.Plot` drawn once, saved once per format.

A plot is drawn (its artists built, its margins fixed by the builder) once and saved as SVG for
the HTML, with the text as paths (no font is needed to show it) and ids prefixed by the
figure's key (many figures sit inline in one page), and as PDF for the PDF report: matplotlib's
own vector output, placed on the page as it is (:mod:`reports.pdf`), with its text kept as text
in a Type 3 font of the glyphs it uses (a TrueType subset, fonttype 42, cost 0.4-0.7 s of font
subsetting per figure). No figure goes through a bitmap.

Plots are independent jobs: :func:`render_figures` draws them in a pool of processes (``jobs``,
default :func:`set_jobs`'s value, else the machine's cores), or with any ``map`` it is given
(``map`` itself for one process, a Dask client's, ...).
"""

from __future__ import annotations

import builtins
import io
import multiprocessing
import os
import re
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Callable, Iterable

import matplotlib

from .document import Document, Plot

__all__ = ["Drawing", "render_figure", "render_figures", "set_jobs", "FORMATS"]

FORMATS = ("svg", "pdf")
_ID = re.compile(r'(\bid=")([^"]+)(")')
_REFERENCE = re.compile(r'((?:xlink:)?href="#|url\(#)([^")]+)')
_RC = {"svg.fonttype": "path", "pdf.fonttype": 3, "svg.hashsalt": None}
_jobs: int | None = None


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


def set_jobs(jobs: int | None) -> None:
    """The number of processes :func:`render_figures` uses by default (None: the machine's cores)."""
    global _jobs
    _jobs = jobs


def render_figures(document: Document, map: Callable[..., Iterable] | None = None, *,
                   jobs: int | None = None) -> dict[str, Drawing]:
    """Every figure of ``document`` drawn, by key.

    ``map`` runs the jobs if given (e.g. a pool's ``map``); otherwise ``jobs`` processes draw
    them (default: :func:`set_jobs`'s value, else the machine's cores; 1 draws them here).
    """
    items = [(f.key, f.plot) for f in document.figures]
    if map is not None:
        return {d.key: d for d in map(_job, items)}
    jobs = min(jobs or _jobs or os.cpu_count() or 1, len(items))
    if jobs <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        return {d.key: d for d in builtins.map(_job, items)}
    # forked workers start with matplotlib and the builders already imported
    with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("fork")) as pool:
        return {d.key: d for d in pool.map(_job, items, chunksize=max(1, len(items) // (4 * jobs)))}

