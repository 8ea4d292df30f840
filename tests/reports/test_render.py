"""The renderers: HTML that parses, resolves its links and inlines every figure's SVG; a typeset
PDF with the same content (contents, tables, vector figures, page numbers); each figure drawn once
per format; and, with Chromium and poppler (CI installs them), pixels, page count and text fit."""

import html.parser
import re
import subprocess

import numpy as np
import pytest

from reports.document import Document, Figure, Paragraph, Plot, Section, Table
from reports.figures import bode_figure, fit_figure, iteration_figure, time_figure
from reports.html import render_html, write_html
from reports.pdf import write_pdf
from reports.render import drawn_figures, render_figures
from tests.reports.pdf_checks import check_html_in_chromium, check_pdf, require, words

LONG = ("A paragraph long enough to wrap over several lines of the page, with words like "
        "implementation and identification that must never be split inside. ") * 6


@pytest.fixture(scope="module")
def document():
    w = np.logspace(-1, 3, 200)
    t = np.linspace(0, 20, 500)
    rows = tuple((str(n), f"{95 + n / 10:.4f}", "a cell with a long text that has to wrap inside its column " * 2)
                 for n in range(60))   # a table longer than a page: its header repeats
    return Document(
        title="Test report with a title long enough that it must wrap onto a second line of the title page "
              "instead of being cut at the page's edge",
        subtitle="synthetic content",
        sections=(
            Section("Identification", (
                Paragraph("Order table & <fits> are escaped. " + LONG),
                Table("Orders", ("order", "fit %", "note"), rows, key="orders"),
                Figure("Bode", Plot(bode_figure, (w, {"G": 1 / (1j * w + 1), "thesis G": (w, 2 / (1j * w + 1))})),
                       key="fig-bode"),
            )),
            Section("Learning", (
                Figure("Norms", Plot(iteration_figure, ({"rms": 0.5 ** np.arange(10)},), {"ylabel": "rms"}),
                       key="fig-norms"),
                Figure("Output", Plot(time_figure, (t, {"y": np.sin(t)}), {"ylabel": "deg"}), key="fig-out"),
                Figure("Fit", Plot(fit_figure, (t, np.sign(np.sin(t)), np.sin(t), 0.98 * np.sin(t)),
                                   {"ylabel": "deg"}), key="fig-fit"),
            )),
            Section("Short section", (Paragraph("nothing else"),)),
        ),
    )


@pytest.fixture(scope="module")
def drawings(document):
    return render_figures(document)


class _Collector(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids, self.hrefs, self.stack, self.figures_with_svg, self.figures = [], [], [], set(), []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "id" in attrs:
            self.ids.append(attrs["id"])
        if tag == "a" and attrs.get("href", "").startswith("#"):
            self.hrefs.append(attrs["href"][1:])
        if tag == "figure":
            self.figures.append(attrs["id"])
        if tag == "svg":
            open_figures = [i for tag_, i in self.stack if tag_ == "figure"]
            if open_figures:
                self.figures_with_svg.add(open_figures[-1])
        self.stack.append((tag, attrs.get("id")))

    def handle_endtag(self, tag):
        while self.stack:
            if self.stack.pop()[0] == tag:
                break


def test_html_parses_links_resolve_figures_are_inline_and_ids_unique(document, drawings):
    text = render_html(document, drawings)
    parser = _Collector()
    parser.feed(text)
    assert parser.hrefs == ["identification", "learning", "short-section"]
    assert set(parser.hrefs) <= set(parser.ids)
    assert parser.figures == ["fig-bode", "fig-norms", "fig-out", "fig-fit"]
    assert parser.figures_with_svg == set(parser.figures)
    assert len(parser.ids) == len(set(parser.ids))  # the SVGs' own ids are prefixed per figure
    assert "&amp; &lt;fits&gt;" in text
    assert "Figure 4: Fit" in text and "Table 1: Orders" in text   # numbered through the report
    assert not re.search(r'(src|href)="(https?:|//)', text)  # self-contained, no network


def test_each_figure_is_drawn_once_for_both_formats(monkeypatch):
    calls = []
    original = Plot.draw

    def counting(self):
        calls.append(self.args[0])
        return original(self)

    monkeypatch.setattr(Plot, "draw", counting)
    plots = [Figure(f"n{k}", Plot(iteration_figure, ({f"curve {k}": [1.0, 0.5]},), {"ylabel": "rms"}), key=f"f{k}")
             for k in range(2)]
    drawn = render_figures(Document("t", "s", (Section("S", tuple(plots)),)), jobs=1)   # counted in this process
    assert [sorted(c) for c in calls] == [["curve 0"], ["curve 1"]]   # one draw per figure
    for drawing in drawn.values():
        assert drawing.svg.startswith("<svg") and drawing.pdf.startswith(b"%PDF")
        assert "<text" not in drawing.svg   # text as paths: no font needed to show it


def test_one_pass_writes_what_savefig_writes_in_each_format():
    import io

    import matplotlib
    from pypdf import PdfReader

    from reports.figures import cover_figure
    from reports.render import _RC, _inline_svg, render_figure

    w = np.logspace(-1, 3, 60)
    plot = Plot(cover_figure, (w, np.abs(np.sin(np.outer(w, [1.0, 2.0]))) + 1e-3, {"W2": w / (w + 10)}),
                {"label": "|G_i/Gn - 1|", "ylabel": "relative error", "title": "cover"})
    drawing = render_figure(plot, "fig-c")
    figure = plot.draw()
    assert figure.get_layout_engine() is None   # so the one-pass path is the one taken
    with matplotlib.rc_context({**_RC, "svg.hashsalt": "fig-c"}):
        text, data = io.StringIO(), io.BytesIO()
        figure.savefig(text, format="svg", metadata={"Date": None})
        figure.savefig(data, format="pdf", metadata={"CreationDate": None})
    assert drawing.svg == _inline_svg(text.getvalue(), "fig-c")   # the SVG renderer sees the same calls
    # the PDF: same page, same text (placed with the SVG's glyph metrics: positions may move a
    # fraction of a point, the words may not)
    ours, theirs = PdfReader(io.BytesIO(drawing.pdf)), PdfReader(io.BytesIO(data.getvalue()))
    assert len(ours.pages) == len(theirs.pages) == 1
    assert [float(v) for v in ours.pages[0].mediabox] == [float(v) for v in theirs.pages[0].mediabox]
    assert ours.pages[0].extract_text().split() == theirs.pages[0].extract_text().split()


def test_a_pool_of_processes_draws_the_same_figures(document, drawings):
    # the fixture drew them in a pool (jobs default to the cores); this process draws them alone
    serial = render_figures(document, jobs=1)
    assert list(serial) == list(drawings) == [f.key for f in document.figures]
    for key, drawing in serial.items():
        assert drawing.svg == drawings[key].svg   # ids salted by key, no dates: byte for byte
        assert drawing.pdf == drawings[key].pdf


def test_figures_drawn_while_the_caller_goes_on_are_the_same_drawings(document, drawings):
    with drawn_figures(document, jobs=2) as pending:
        assert list(pending) == [f.key for f in document.figures] and len(pending) == len(drawings)
        for key in reversed(list(pending)):   # any order of lookups; each waits for its own figure
            assert pending[key].svg == drawings[key].svg and pending[key].pdf == drawings[key].pdf


def _failing_figure():
    raise RuntimeError("this plot cannot be drawn")


def test_a_figure_that_fails_in_the_pool_raises_where_it_is_looked_up():
    import gc

    good = Plot(time_figure, (np.linspace(0, 1, 11), {"y": np.linspace(0, 1, 11)}),
                {"ylabel": "y"})
    document = Document("t", "s", (Section("S", (Figure("ok", good, key="ok"),
                                                 Figure("bad", Plot(_failing_figure), key="bad"))),))
    with pytest.raises(RuntimeError, match="cannot be drawn"):
        with drawn_figures(document, jobs=2) as pending:
            assert pending["ok"].svg.startswith("<svg")
            pending["bad"]
    assert gc.get_freeze_count() == 0


def test_the_collector_is_frozen_only_while_drawing(monkeypatch):
    import gc

    document = Document("t", "s", (Section("S", (Figure("f", Plot(_failing_figure), key="f"),)),))
    frozen = []
    original = Plot.draw

    def seen(self):
        frozen.append(gc.get_freeze_count())
        return original(self)

    monkeypatch.setattr(Plot, "draw", seen)
    with pytest.raises(RuntimeError, match="cannot be drawn"):
        render_figures(document, jobs=1)
    assert frozen and frozen[0] > 1000   # the objects alive before drawing were frozen...
    assert gc.get_freeze_count() == 0    # ...and are the collector's again, even after a failure


def test_figures_have_no_minor_ticks_and_fixed_margins():
    w = np.logspace(-1, 3, 50)
    figure = Plot(bode_figure, (w, {"G": 1 / (1j * w + 1)}), {"title": "t"}).draw()
    assert figure.get_layout_engine() is None   # margins set by the builder, no layout pass
    for ax in figure.axes:
        assert ax.xaxis.get_minorticklocs().size == 0
        labels = ax.xaxis.get_major_formatter().format_ticks(ax.xaxis.get_majorticklocs())
        assert "10\u00b2" in labels and not any("$" in label for label in labels)   # plain text, not mathtext
    top = figure.axes[0].get_position()
    assert 0 < top.x0 < 0.2 and 0.8 < top.x1 < 1 and top.y1 < 1


@pytest.fixture(scope="module")
def layout(document, drawings, tmp_path_factory):
    return write_pdf(document, tmp_path_factory.mktemp("pdf") / "r.pdf", drawings)


def test_pdf_sections_pages_and_figures(document, layout):
    data = layout.path.read_bytes()
    assert data.startswith(b"%PDF")
    assert len(re.findall(rb"/Type\s*/Page\b", data)) == layout.pages
    firsts = [layout.section_pages[s.anchor][0] for s in document.sections]
    assert firsts == sorted(firsts) and firsts[0] == 2  # page 1: title and contents
    assert all(first <= last for first, last in layout.section_pages.values())
    assert set(layout.figure_pages) == {f.key for f in document.figures}
    # the 60-row table spans pages; the short last section shares a page instead of starting one
    first, last = layout.section_pages["identification"]
    assert last > first
    assert layout.section_pages["short-section"][0] == layout.section_pages["learning"][1]


def test_pdf_text_is_real_text_wrapped_at_words_with_page_numbers(layout):
    require("pdftotext")
    found = [w[3] for w in words(layout.path)]
    assert found.count("implementation") >= 6 and "implementatio" not in found   # never split inside a word
    assert "prefix" not in found
    assert found.count("page") >= layout.pages and f"{layout.pages}" in found
    text = subprocess.run(["pdftotext", "-f", "1", "-l", "1", str(layout.path), "-"], check=True,
                          capture_output=True, text=True).stdout
    assert "instead of being cut at the page's edge" in " ".join(text.split())   # the whole title


def test_pdf_renders_every_figure_within_its_page(document, layout, tmp_path):
    numbers = document.numbers()
    index = {"pages": layout.pages, "sections": [
        {"figures": [f.key for f in s.figures], "figure_pages": {f.key: layout.figure_pages[f.key] for f in s.figures},
         "numbers": {f.key: numbers[f.key] for f in s.figures}} for s in document.sections]}
    check_pdf(layout.path, index, tmp_path)


def test_html_renders_in_headless_chromium(document, drawings, tmp_path):
    check_html_in_chromium(write_html(document, tmp_path / "r.html", drawings), tmp_path, height=2400)
