"""The renderers: HTML that parses, resolves its links and embeds every figure; a PDF with a
page or more per section; and, where Chromium and pdftoppm exist, pixels that are not blank."""

import html.parser
import re
import shutil
import subprocess

import numpy as np
import pytest

from reports.document import Document, Figure, Paragraph, Section, Table
from reports.figures import bode_figure, iteration_figure, time_figure
from reports.html import render_html, write_html
from reports.pdf import write_pdf


@pytest.fixture(scope="module")
def document():
    w = np.logspace(-1, 3, 200)
    t = np.linspace(0, 20, 500)
    return Document(
        title="Test report",
        subtitle="synthetic content",
        sections=(
            Section("Identification", (
                Paragraph("Order table & <fits> are escaped."),
                Table("Table 1", ("order", "fit %"), (("3", "95.1"), ("4", "95.3")), key="orders"),
                Figure("Bode", bode_figure(w, {"G": 1 / (1j * w + 1)}), key="fig-bode"),
            )),
            Section("Learning", (
                Figure("Norms", iteration_figure({"rms": 0.5 ** np.arange(10)}, ylabel="rms"), key="fig-norms"),
                Figure("Output", time_figure(t, {"y": np.sin(t)}, ylabel="deg"), key="fig-out"),
            )),
            Section("Empty section", (Paragraph("nothing else"),)),
        ),
    )


class _Collector(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids, self.hrefs, self.stack, self.figures_with_svg, self.figures = set(), [], [], set(), []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "id" in attrs:
            self.ids.add(attrs["id"])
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


def test_html_parses_links_resolve_and_figures_are_inline(document):
    text = render_html(document)
    parser = _Collector()
    parser.feed(text)
    assert parser.hrefs == ["identification", "learning", "empty-section"]
    assert set(parser.hrefs) <= parser.ids
    assert parser.figures == ["fig-bode", "fig-norms", "fig-out"]
    assert parser.figures_with_svg == set(parser.figures)
    assert "&amp; &lt;fits&gt;" in text
    assert not re.search(r'(src|href)="(https?:|//)', text)  # self-contained, no network


def test_pdf_has_a_page_or_more_per_section(document, tmp_path):
    layout = write_pdf(document, tmp_path / "r.pdf")
    data = (tmp_path / "r.pdf").read_bytes()
    assert data.startswith(b"%PDF")
    assert len(re.findall(rb"/Type\s*/Page\b", data)) == layout.pages
    firsts = [layout.section_pages[s.anchor][0] for s in document.sections]
    assert firsts == sorted(set(firsts)) and firsts[0] == 2  # page 1 is the title page
    assert all(last >= first for first, last in layout.section_pages.values())
    assert layout.pages >= 1 + len(document.sections)


def _not_blank(png_path):
    import matplotlib.image
    pixels = matplotlib.image.imread(png_path)[..., :3]
    return float(pixels.std()) > 0.02 and float((pixels.mean(axis=2) < 0.5).mean()) > 0.001


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="Chromium not installed (Debian: apt-get install chromium); HTML pixels not checked")
def test_html_renders_in_headless_chromium(document, tmp_path):
    page = write_html(document, tmp_path / "r.html")
    shot = tmp_path / "shot.png"
    subprocess.run(
        ["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}", "--window-size=1200,2400",
         page.as_uri()],
        check=True, capture_output=True, timeout=120,
    )
    assert _not_blank(shot)


@pytest.mark.skipif(shutil.which("pdftoppm") is None,
                    reason="pdftoppm not installed (Debian: apt-get install poppler-utils); PDF pixels not checked")
def test_pdf_pages_render_with_pdftoppm(document, tmp_path):
    layout = write_pdf(document, tmp_path / "r.pdf")
    subprocess.run(["pdftoppm", "-png", "-r", "40", str(layout.path), str(tmp_path / "page")],
                   check=True, capture_output=True, timeout=120)
    pages = sorted(tmp_path.glob("page-*.png"))
    assert len(pages) == layout.pages
    assert all(_not_blank(p) for p in pages)
