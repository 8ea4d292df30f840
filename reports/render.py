"""Drawing the report's figures: each :class:`~reports.document.Plot` drawn once, saved once per format.

A plot is drawn (its artists built, its margins fixed by the builder) once, in one pass that
writes both formats: SVG for the HTML, with the text as paths (no font is needed to show it) and
ids prefixed by the figure's key (many figures sit inline in one page), and PDF for the PDF
report: matplotlib's own vector output, placed on the page as it is (:mod:`reports.pdf`), with
its text kept as text in a Type 3 font of the glyphs it uses (a TrueType subset, fonttype 42,
cost 0.4-0.7 s of font subsetting per figure). No figure goes through a bitmap.

One pass, not one ``savefig`` per format: part of a vector save is the artists' own work (tick
placement, text layout, transforms), the same for both formats, so :class:`_Both` hands every
drawing call of one ``figure.draw`` to matplotlib's SVG and PDF renderers alike (a tenth of the
thesis report's drawing time; the rest is per format: glyphs, path output, and building the
artists, which a second save reuses anyway). The SVG is byte for byte what ``savefig`` writes;
the PDF's text is placed with the SVG renderer's (unhinted) glyph metrics, within a fraction of
a point of its own.

Plots are independent jobs: :func:`render_figures` draws them in a pool of processes (``jobs``,
default :func:`set_jobs`'s value, else the machine's cores), or with any ``map`` it is given
(``map`` itself for one process, a Dask client's, ...).
"""

from __future__ import annotations

import builtins
import contextlib
import gc
import io
import multiprocessing
import os
import re
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from collections.abc import Callable, Iterable, Iterator, Mapping

import matplotlib

from .document import Document, Plot

__all__ = ["Drawing", "render_figure", "render_figures", "drawn_figures", "set_jobs", "FORMATS"]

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
        if figure.get_layout_engine() is None:
            text, data = _save_both(figure)
        else:   # a layout engine sizes the figure per format: matplotlib's own two passes
            text, data = io.StringIO(), io.BytesIO()
            figure.savefig(text, format="svg", metadata={"Date": None})
            figure.savefig(data, format="pdf", metadata={"CreationDate": None})
    return Drawing(key, _inline_svg(text.getvalue(), key), data.getvalue())


def _save_both(figure) -> tuple[io.StringIO, io.BytesIO]:
    """SVG and PDF of ``figure`` from one ``figure.draw``: what ``print_svg`` and ``print_pdf``
    (matplotlib 3.8-3.11) each set up, with one drawing pass feeding both renderers."""
    from matplotlib.backends.backend_mixed import MixedModeRenderer
    from matplotlib.backends.backend_pdf import PdfFile, RendererPdf
    from matplotlib.backends.backend_svg import RendererSVG

    text, data = io.StringIO(), io.BytesIO()
    dpi = figure.dpi
    figure.dpi = 72   # both formats count 72 points to the inch
    try:
        width, height = figure.get_size_inches()
        svg = RendererSVG(width * 72, height * 72, text, image_dpi=dpi, metadata={"Date": None})
        pdf_file = PdfFile(data, metadata={"CreationDate": None})
        pdf_file.newPage(width, height)
        pdf = RendererPdf(pdf_file, dpi, height, width)
        renderer = MixedModeRenderer(figure, width, height, dpi, _Both(svg, pdf))
        figure.draw(renderer)
        renderer.finalize()
        pdf_file.finalize()
        pdf_file.close()
    finally:
        figure.dpi = dpi
    return text, data


class _Both:
    """A renderer that passes every drawing call to two vector renderers; layout questions (text
    extents, canvas size, ...) are answered by the first. A rasterized artist goes through
    ``MixedModeRenderer`` around it, which hands the bitmap to both as an image. The PDF counts y up from the bottom
    where the SVG counts it down from the top: text positions arrive flipped for the first
    (``flipy``) and are flipped back for a renderer that does not flip."""

    def __init__(self, first, second):
        self._renderers = (first, second)
        self._raster_depth = 0
        self._rasterizing = False

    def __getattr__(self, name):
        return getattr(self._renderers[0], name)

    def new_gc(self):
        return _BothGC(tuple(r.new_gc() for r in self._renderers))

    def _each(self, name, gc, *args, **kwargs):
        for renderer, own in zip(self._renderers, gc.parts):
            getattr(renderer, name)(own, *args, **kwargs)

    def draw_path(self, gc, *args, **kwargs):
        self._each("draw_path", gc, *args, **kwargs)

    def draw_markers(self, gc, *args, **kwargs):
        self._each("draw_markers", gc, *args, **kwargs)

    def draw_path_collection(self, gc, *args, **kwargs):
        self._each("draw_path_collection", gc, *args, **kwargs)

    def draw_quad_mesh(self, gc, *args, **kwargs):
        self._each("draw_quad_mesh", gc, *args, **kwargs)

    def draw_gouraud_triangles(self, gc, *args, **kwargs):
        self._each("draw_gouraud_triangles", gc, *args, **kwargs)

    def draw_image(self, gc, *args, **kwargs):
        self._each("draw_image", gc, *args, **kwargs)

    def draw_text(self, gc, x, y, *args, **kwargs):
        self._text("draw_text", gc, x, y, *args, **kwargs)

    def draw_tex(self, gc, x, y, *args, **kwargs):
        self._text("draw_tex", gc, x, y, *args, **kwargs)

    def _text(self, name, gc, x, y, *args, **kwargs):
        flipped = self._renderers[0].flipy()
        height = self._renderers[0].get_canvas_width_height()[1]
        for renderer, own in zip(self._renderers, gc.parts):
            y_own = y if renderer.flipy() == flipped else height - y
            getattr(renderer, name)(own, x, y_own, *args, **kwargs)

    def open_group(self, *args, **kwargs):
        for renderer in self._renderers:
            renderer.open_group(*args, **kwargs)

    def close_group(self, *args, **kwargs):
        for renderer in self._renderers:
            renderer.close_group(*args, **kwargs)

    def finalize(self):
        for renderer in self._renderers:
            renderer.finalize()


class _BothGC:
    """The graphics contexts of :class:`_Both`'s renderers, set alike; read from the first."""

    def __init__(self, parts):
        self.parts = parts

    def __getattr__(self, name):
        attribute = getattr(self.parts[0], name)
        if not (callable(attribute) and (name.startswith("set_") or name == "restore")):
            return attribute

        def each(*args, **kwargs):
            for part in self.parts:
                getattr(part, name)(*args, **kwargs)
        return each

    def copy_properties(self, gc):
        for part, other in zip(self.parts, gc.parts):
            part.copy_properties(other)


def _inline_svg(text: str, key: str) -> str:
    """A standalone ``<svg>`` element: no XML prolog or metadata, ids unique to the figure."""
    text = text[text.index("<svg"):]
    text = re.sub(r"<metadata>.*?</metadata>\s*", "", text, flags=re.S)
    prefix = re.sub(r"\W", "_", key)
    text = _ID.sub(rf"\g<1>{prefix}_\g<2>\g<3>", text)   # a template, not a call per match
    return _REFERENCE.sub(rf"\g<1>{prefix}_\g<2>", text)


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
    if map is not None:
        return {d.key: d for d in map(_job, [(f.key, f.plot) for f in document.figures])}
    with drawn_figures(document, jobs=jobs) as drawings:
        return dict(drawings)


@contextlib.contextmanager
def drawn_figures(document: Document, *, jobs: int | None = None) -> Iterator[Mapping[str, Drawing]]:
    """Every figure of ``document`` by key, as its drawing finishes: with more than one process,
    the pool draws while the caller goes on (typesetting the PDF's text, say), and looking a
    figure up waits for that figure only. Submitted in document order, so a reader that takes
    the figures in that order rarely waits. Same drawings as :func:`render_figures`; a drawing's
    error is raised where the figure is looked up, and the pool is stopped on leaving."""
    items = [(f.key, f.plot) for f in document.figures]
    jobs = min(jobs or _jobs or os.cpu_count() or 1, len(items))
    with _frozen_gc():
        if jobs <= 1 or "fork" not in multiprocessing.get_all_start_methods():
            yield {d.key: d for d in builtins.map(_job, items)}
            return
        # forked workers start with matplotlib and the builders already imported
        pool = ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("fork"))
        try:
            yield _Pending({key: pool.submit(_job, (key, plot)) for key, plot in items})
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown(wait=True)


class _Pending(Mapping):
    """Futures of drawings, read as the drawings (each lookup waits for its own)."""

    def __init__(self, futures):
        self._futures = futures

    def __getitem__(self, key: str) -> Drawing:
        return self._futures[key].result()

    def __iter__(self):
        return iter(self._futures)

    def __len__(self):
        return len(self._futures)


@contextlib.contextmanager
def _frozen_gc():
    """The objects alive before drawing (the imported libraries, the document: some 150,000)
    left out of the garbage collector's passes while the figures are drawn: the drawing's
    artists trigger some 300 collections, and the full ones traversed all of those objects
    every time. On the thesis report, drawn in one process alternately with and without: the
    collector's time 0.49 -> 0.26 s, the drawing's CPU 4.7 -> 4.0 s (less of the cache
    spent on old objects, too). Frozen before the fork, as the gc module's documentation advises, a worker's
    collections also leave the parent's pages unwritten (no copy-on-write)."""
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()

