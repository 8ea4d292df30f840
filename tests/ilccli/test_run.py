"""`ilc run` end to end on a small case: the report, the cache, and runs that fail or are interrupted.

The small case (tests/ilccli/small_case.toml) runs every stage with few orders and iterations,
so these tests check the mechanism and the report, not the thesis figures (other tests do)."""

import html.parser
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ilcbase.artifacts import read_artifact
from ilccli.main import main

SMALL = Path(__file__).with_name("small_case.toml")


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "case"
    assert main(["-q", "run", str(SMALL), "--out", str(out)]) == 0
    return out


def _statuses(case_dir):
    return {s["name"]: s["status"] for s in read_artifact(case_dir / "pipeline.json").payload["stages"]}


def test_run_prints_report_paths_last(tmp_path, capsys, case):
    copy = tmp_path / "copy"
    shutil.copytree(case, copy)
    assert main(["-q", "run", str(SMALL), "--out", str(copy)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-2].endswith("report.html") and lines[-1].strip().endswith("report.pdf")


class _Page(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids, self.links, self.figures, self.svg_in, self.open = set(), [], [], set(), []
        self.tables, self._table, self._row, self._cell = {}, None, None, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "a" and a.get("href", "").startswith("#"):
            self.links.append(a["href"][1:])
        if tag == "figure":
            self.figures.append(a["id"])
        if tag == "svg" and self.open and self.open[-1]:
            self.svg_in.add(self.open[-1])
        if tag == "figure":
            self.open.append(a["id"])
        if tag == "table":
            self._table = self.tables.setdefault(a.get("id"), [])
        if tag == "tr" and self._table is not None:
            self._row = []
            self._table.append(self._row)
        if tag in ("td", "th") and self._row is not None:
            self._cell = []

    def handle_endtag(self, tag):
        if tag == "figure":
            self.open.pop()
        if tag in ("td", "th") and self._cell is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        if tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


@pytest.fixture(scope="module")
def page(case):
    parser = _Page()
    parser.feed((case / "report.html").read_text(encoding="utf-8"))
    return parser


def test_html_contents_links_resolve_and_every_figure_is_inline_svg(page, case):
    index = read_artifact(case / "report.json").payload
    anchors = [s["anchor"] for s in index["sections"]]
    assert page.links == anchors and set(anchors) <= page.ids
    expected = [f for s in index["sections"] for f in s["figures"]]
    assert page.figures == expected and len(expected) >= 15
    assert page.svg_in == set(expected)
    text = (case / "report.html").read_text(encoding="utf-8")
    assert "<script" not in text and 'src="http' not in text


def test_thesis_vs_run_table_holds_the_artifacts_numbers(page, case):
    rows = {r[0]: r for r in page.tables["thesis-vs-run-table"][1:]}
    selection = read_artifact(case / "link2/identify/plant.json").payload["selection"]
    assert f"{selection['validation_fit']:.4f}" in rows["link 2: best fit %"][3]
    assert rows["link 2: best fit %"][2] == "95.8855 (order 3)"
    controller = read_artifact(case / "link2/design/controller.json").payload
    cell = rows["link 2: robust performance peak, designed controller"][3]
    assert f"{controller['mu_peak']:.5f}" in cell and f"{controller['mu_peak_full']:.5f}" in cell
    thesis = read_artifact(case / "thesis/analyze/analysis.json").payload
    assert f"{thesis['peak']:.5f}" in rows["thesis controller on (4.11): peak"][3]
    trials = read_artifact(case / "link2/simulate/trials-thesis.json").payload["trials"]
    assert f"{trials['limit_rms']:.4g}" in rows["robust ILC, W1 = 1/(0.09 s + 1): RMS error"][3]


def test_pdf_has_a_page_or_more_per_section(case):
    index = read_artifact(case / "report.json").payload
    pages = [tuple(s["pages"]) for s in index["sections"]]
    assert all(last >= first for first, last in pages)
    assert [p[0] for p in pages] == sorted({p[0] for p in pages})  # each section starts a page of its own
    data = (case / "report.pdf").read_bytes()
    import re
    assert len(re.findall(rb"/Type\s*/Page\b", data)) == index["pages"] >= len(pages) + 1


def _not_blank(png):
    import matplotlib.image
    pixels = matplotlib.image.imread(png)[..., :3]
    return float(pixels.std()) > 0.02


@pytest.mark.skipif(shutil.which("chromium") is None or shutil.which("pdftoppm") is None,
                    reason="needs Chromium and pdftoppm (Debian: apt-get install chromium poppler-utils)")
def test_report_renders_in_chromium_and_pdftoppm(case, tmp_path):
    shot = tmp_path / "html.png"
    subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                    "--disable-background-networking", "--disable-component-update", "--disable-sync",
                    f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}", "--window-size=1100,3000",
                    (case / "report.html").as_uri()], check=True, capture_output=True, timeout=180)
    assert _not_blank(shot)
    subprocess.run(["pdftoppm", "-png", "-r", "30", str(case / "report.pdf"), str(tmp_path / "p")],
                   check=True, capture_output=True, timeout=180)
    pages = sorted(tmp_path.glob("p-*.png"))
    assert len(pages) == read_artifact(case / "report.json").payload["pages"]
    assert all(_not_blank(p) for p in pages)


def test_second_run_redoes_nothing(case, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(case, copy)
    written = [*copy.rglob("*.npz"), copy / "report.html", copy / "report.pdf"]
    before = {p: p.stat().st_mtime_ns for p in written}
    assert main(["-q", "run", str(SMALL), "--out", str(copy)]) == 0
    assert set(_statuses(copy).values()) == {"cached"}
    assert {p: p.stat().st_mtime_ns for p in written} == before  # artifacts and the report untouched


def test_changing_a_weight_reruns_design_and_after_not_identification(case, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(case, copy)
    config = tmp_path / "w1.toml"
    config.write_text(SMALL.read_text().replace("[design]\n", '[design]\nw1 = "1/(0.1s+1)"\n'))
    assert main(["-q", "run", str(config), "--out", str(copy)]) == 0
    status = _statuses(copy)
    assert {k: v for k, v in status.items() if v == "cached"}.keys() == {
        "link2/identify", "link2/reduce", "thesis/analyze", "arm/adaptive"}
    assert read_artifact(copy / "link2/design/controller.json").provenance["config"]["w1"] == "1/(0.1s+1)"


def test_a_failing_stage_keeps_earlier_artifacts_and_nothing_partial(case, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(case, copy)
    good = (copy / "link2/design/controller.json").read_bytes()
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL.read_text().replace("[design]\n", '[design]\nw1 = "1/(0.09s-1)"\n'))
    assert main(["-q", "run", str(bad), "--out", str(copy)]) == 2
    assert "unstable" in capsys.readouterr().err
    assert (copy / "link2/design/controller.json").read_bytes() == good
    assert not list(copy.rglob("*.tmp"))
    assert main(["-q", "run", str(SMALL), "--out", str(copy)]) == 0
    assert set(_statuses(copy).values()) == {"cached"}  # the failed run lost nothing


def test_sigint_leaves_finished_stages_and_the_next_run_resumes(tmp_path):
    out = tmp_path / "case"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "ilccli", "-q", "run", str(SMALL), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    stamp = out / "link2" / "identify" / ".stamp.json"
    deadline = time.monotonic() + 120
    while not stamp.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert stamp.exists(), proc.communicate()[1].decode()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err.decode()
    assert "interrupted" in err.decode()
    assert not list(out.rglob("*.tmp"))
    plant = read_artifact(out / "link2/identify/plant.json", "plant")  # complete and readable
    assert plant.payload["order"] in (3, 4, 5)
    assert not (out / "report.html").exists()
    assert main(["-q", "run", str(SMALL), "--out", str(out)]) == 0
    status = _statuses(out)
    assert status["link2/identify"] == "cached"
    assert (out / "report.html").exists()
    assert np.isfinite(read_artifact(out / "link2/design/controller.json").payload["mu_peak"])
