"""`ilc run` end to end on a small thesis-like case: the report, the cache, and runs that fail or are interrupted.

The small case (tests/ilccli/small_case.toml) runs every stage of the thesis case (link 2 on
the bundled records, the thesis controller, the thesis's reference models, adaptive ILC) with
few orders and iterations, so these tests check the mechanism and the report, not the thesis
figures (other tests do). Cases of named links of one's own: test_run_links.py."""

import html
import html.parser
import re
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
from tests.reports.pdf_checks import check_html_in_chromium, check_pdf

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
    assert page.figures == expected and len(expected) >= 18
    assert page.svg_in == set(expected)
    text = (case / "report.html").read_text(encoding="utf-8")
    assert "<script" not in text and 'src="http' not in text


def test_thesis_vs_run_table_holds_the_artifacts_numbers_and_a_verdict_per_row(page, case):
    table = page.tables["thesis-vs-run-table"]
    assert table[0] == ["quantity", "thesis", "thesis value", "this run", "tolerance", "verdict"]
    rows = {r[0]: r for r in table[1:]}
    assert {r[5] for r in rows.values()} <= {"match", "differs"} and all(r[4] for r in rows.values())
    selection = read_artifact(case / "link2/identify/plant.json").payload["selection"]
    fit = rows["link2: best validation fit %"]
    assert fit[2] == "95.8855" and fit[3] == f"{selection['validation_fit']:.4f}"
    assert fit[5] == ("match" if abs(selection["validation_fit"] - 95.8855) <= 1 else "differs")
    controller = read_artifact(case / "link2/design/controller.json").payload
    cell = rows["link2: robust performance peak, designed controller"][3]
    assert f"{controller['mu_peak']:.5f}" in cell and f"{controller['mu_peak_full']:.5f}" in cell
    thesis = read_artifact(case / "thesis/analyze/analysis.json").payload
    peak = rows["thesis controller on (4.11): peak"]
    assert peak[3] == f"{thesis['peak']:.5f}"
    # recomputed from (4.11) and the printed controller: within 0.1 % of the printed 0.6312
    assert peak[5] == "match" and abs(thesis["peak"] - 0.6312) <= 1e-3 * 0.6312
    trials = read_artifact(case / "link2/simulate/trials-thesis.json").payload["trials"]
    assert f"{trials['limit_rms']:.4g}" in rows["link2: robust ILC, W1 = 1/(0.09 s + 1)"][3]
    unity = read_artifact(case / "link2/simulate/trials-unity.json").payload["trials"]["rms"]
    assert rows["link2: robust ILC, W1 = 1"][5] == ("match" if unity[-1] <= 1e-3 * unity[0] else "differs")


def test_summary_lists_the_rows_that_differ(page, case):
    text = (case / "report.html").read_text(encoding="utf-8")
    summary = text[text.index('id="summary"'):text.index('id="thesis-vs-run"')]
    differ = [r[0] for r in page.tables["thesis-vs-run-table"][1:] if r[5] == "differs"]
    assert differ, "the small case cannot match the thesis everywhere (3 D-K iterations, orders 3-5)"
    for quantity in differ:
        assert html.escape(quantity, quote=False) in summary


def test_pdf_sections_in_order_and_page_count(case):
    index = read_artifact(case / "report.json").payload
    pages = [tuple(s["pages"]) for s in index["sections"]]
    assert all(1 <= first <= last <= index["pages"] for first, last in pages)
    assert [p[0] for p in pages] == sorted(p[0] for p in pages) and pages[0][0] == 2  # contents on page 1
    data = (case / "report.pdf").read_bytes()
    assert len(re.findall(rb"/Type\s*/Page\b", data)) == index["pages"]


def test_report_renders_in_chromium_and_the_pdf_has_every_figure_and_no_overflow(case, tmp_path):
    check_html_in_chromium(case / "report.html", tmp_path)
    check_pdf(case / "report.pdf", read_artifact(case / "report.json").payload, tmp_path)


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
        "link2/identify", "link2/reduce", "thesis/analyze", "thesis/export", "thesis/reference", "arm/adaptive"}
    assert read_artifact(copy / "link2/design/controller.json").provenance["config"]["w1"] == "1/(0.1s+1)"


def test_a_failing_stage_keeps_earlier_artifacts_and_nothing_partial(case, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(case, copy)
    good = (copy / "link2/reduce/nominal.json").read_bytes()
    bad = tmp_path / "bad.toml"
    # valid as a configuration; only the reduce stage can know the identified plant has fewer states
    bad.write_text(SMALL.read_text().replace("[identify]\n", "[reduce]\norder = 50\n[identify]\n"))
    assert main(["-q", "run", str(bad), "--out", str(copy)]) == 2
    assert "'order' must be an integer from 0 to" in capsys.readouterr().err
    assert (copy / "link2/reduce/nominal.json").read_bytes() == good
    assert (copy / "link2/identify/.stamp.json").is_file()
    assert not list(copy.rglob("*.tmp"))
    assert main(["-q", "run", str(SMALL), "--out", str(copy)]) == 0
    assert set(_statuses(copy).values()) == {"cached"}  # the failed run lost nothing


def test_a_weight_the_design_cannot_use_is_refused_before_any_stage_runs(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL.read_text().replace("[design]\n", '[design]\nw1 = "1/(0.09s-1)"\n'))
    assert main(["-q", "run", str(bad), "--out", str(tmp_path / "out")]) == 2
    assert "'design.w1' = '1/(0.09s-1)'; expected a weight" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


TINY = Path(__file__).with_name("tiny_case.toml")


def test_sigint_leaves_finished_stages_and_the_next_run_resumes(tmp_path):
    out = tmp_path / "case"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "ilccli", "-q", "run", str(TINY), "--out", str(out)],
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
    assert main(["-q", "run", str(TINY), "--out", str(out)]) == 0
    status = _statuses(out)
    assert status["link2/identify"] == "cached"
    assert (out / "report.html").exists()
    assert np.isfinite(read_artifact(out / "link2/design/controller.json").payload["mu_peak"])


def test_a_configured_reference_file_reaches_the_simulation_stage(tmp_path):
    """simulate.reference: the stage runs `ilc simulate --reference FILE` (not the sine's options)
    and hashes the file as an input, so a changed reference reruns it."""
    import io

    import ilcdata
    from ilc import read_trials
    from ilccli.configuration import load_config
    from ilccli.pipeline import StageContext
    from ilccli.run import build_stages

    (tmp_path / "yd.csv").write_text("t,y_d\n" + "".join(f"{k * 0.004!r},{float(10 * np.sin(k * 0.02))!r}\n"
                                                         for k in range(120)))
    (tmp_path / "e.csv").write_text("t,r,u,y\n")   # not read: only the simulation stage is run here
    path = tmp_path / "rig.toml"
    path.write_text('[case]\nstages = ["identify", "reduce", "design", "export", "simulate"]\n[links.elbow]\n'
                    'estimation = "e.csv"\nvalidation = "e.csv"\ndt = 0.004\n[simulate]\nreference = "yd.csv"\n'
                    "iterations = 2\n")
    stage = {s.name: s for s in build_stages(load_config(path), io.StringIO())}["elbow/simulate"]
    assert stage.inputs["reference"] == str(tmp_path.resolve() / "yd.csv")
    from ilccli.main import main

    # the trials run the export: the thesis controller exported at 4 ms
    assert main(["-q", "export", str(ilcdata.path("thesis-controller.json")), "--dt", "0.004", "--plant",
                 str(ilcdata.path("thesis-g2r.json")), "--w1", "thesis", "--w2", "tau=0.01,r0=0.5,rinf=2",
                 "--format", "json", "-o", str(tmp_path / "export")]) == 0
    directory = tmp_path / "elbow-simulate"
    directory.mkdir()
    context = StageContext("elbow/simulate", directory, stage.config, stage.inputs,
                           {"elbow/export": {"export": tmp_path / "export.json"}})
    outputs = stage.action(context)
    trials, _ = read_trials(outputs["design"])
    assert trials.errors.shape == (2, 120)
    np.testing.assert_allclose(trials.reference, 10 * np.sin(np.arange(120) * 0.02), rtol=0, atol=1e-12)


def test_a_cached_rerun_does_not_load_the_heavy_libraries(case, tmp_path):
    from tests.ilccli.test_lazyimport import _probe

    copy = tmp_path / "copy"
    shutil.copytree(case, copy)
    _, state = _probe("-q", "run", str(SMALL), "--out", str(copy))
    assert set(_statuses(copy).values()) == {"cached"}
    assert state == {"ran": [], "control_ss": False}   # not even to check the weights again


def test_a_changed_weight_is_checked_again_on_a_cached_case(case, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(case, copy)
    config = tmp_path / "bad.toml"
    config.write_text(SMALL.read_text() + '\n[links.link2.design]\nw1 = "1/(s-1)"\n')
    assert main(["-q", "run", str(config), "--out", str(copy)]) == 2
    assert "w1" in capsys.readouterr().err


def test_the_report_command_does_not_load_python_control_or_scipy(case, tmp_path):
    # the report reads stored results: python-control and scipy behind it (about a second of
    # CPU to import) are for computing them
    from tests.ilccli.test_lazyimport import _probe

    copy = tmp_path / "copy"
    shutil.copytree(case, copy)
    out, state = _probe("-q", "report", str(copy))
    assert (copy / "report.pdf").stat().st_mtime_ns > (case / "report.pdf").stat().st_mtime_ns
    assert not [m for m in state["ran"] if m.partition(".")[0] in ("control", "scipy")], state
    assert state["control_ss"] is False
