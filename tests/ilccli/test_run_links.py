"""`ilc run` on a rig of one's own: three named links, records of a virtual rig whose plants are
not the thesis's, the report naming what ran; a disabled stage leaves the report.

The records come from `ilc init --example` (sysid.VirtualRig: third-order plants with DC gains
2.5, 2 and 1.5 deg/V, PD control at 4 ms, 0.02 deg noise); the configuration is small (orders
3-6, two D-K iterations, a 300-point check grid, three trials) so the run checks the mechanism."""

import re
import shutil
from pathlib import Path

import pytest

from ilcbase.artifacts import read_artifact
from ilccli.main import main

LINKS = ("base", "shoulder", "elbow")
# Text that belongs to the bundled thesis case only (its records, plants, numbers, figures).
THESIS_MARKERS = ("(4.4)", "(4.5)", "(4.10)", "(4.11)", "0.6312", "1.0781", "95.8855", "95.4855", "link2", "link 2",
                  "Table 4.1", "Table 4.2", "cf. thesis", "thesis controller", "thesis's", "100 sin(0.1571",
                  "0.1571", "virtual rig with", "thesis-g")

CONFIG = """
[case]
name = "arm3"
stages = ["identify", "reduce", "design", "export"]
[links.base]
estimation = "records/base-estimation.csv"
validation = "records/base-validation.csv"
controller = "2,0.05,40"
[links.shoulder]
estimation = "records/shoulder-estimation.csv"
validation = "records/shoulder-validation.csv"
controller = "2.5,0.05,40"
[links.elbow]
estimation = "records/elbow-estimation.csv"
validation = "records/elbow-validation.csv"
controller = "3,0.05,40"
truth = "records/elbow-truth.json"
stages = [{elbow}]
[links.elbow.design]
w1 = "1/(0.2s+1)"
[identify]
orders = "3:6"
[design]
max_iterations = 2
check = "1e-3:1e5:300"
[export]
formats = "json,c"
[simulate]
amplitude = 20.0
omega = 0.5
duration = 6.0
iterations = 3
"""
ALL = '"identify", "reduce", "design", "analyze", "export", "simulate"'
WITHOUT_SIMULATE = '"identify", "reduce", "design", "analyze", "export"'


def _text(html: str) -> str:
    """The report's words: no SVG, no markup, and not the provenance's dump of every configuration key."""
    html = re.sub(r"<svg.*?</svg>", "", html, flags=re.S)
    html = html[:html.index('id="provenance"')]
    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", html))


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    root = tmp_path_factory.mktemp("rig")
    assert main(["-q", "init", str(root), "--example", "--links", ",".join(LINKS)]) == 0
    (root / "fast.toml").write_text(CONFIG.replace("{elbow}", ALL))
    (root / "no-simulate.toml").write_text(CONFIG.replace("{elbow}", WITHOUT_SIMULATE))
    out = root / "out"
    assert main(["-q", "run", str(root / "fast.toml"), "--out", str(out)]) == 0
    return root, out


def test_the_report_names_the_links_records_and_reference_and_has_no_thesis_text(rig):
    root, out = rig
    text = _text((out / "report.html").read_text(encoding="utf-8"))
    for link in LINKS:
        assert f"{link}-estimation.csv" in text and f"{link}-validation.csv" in text
        assert f"{link}: closed-loop identification" in text
    assert "y_d = 20 sin(0.5 t) deg over 6 s" in text
    assert "elbow-truth.json" in text
    found = [m for m in THESIS_MARKERS if m in text]
    assert not found, f"thesis-case text in a report of one's own rig: {found}"
    assert "Thesis vs this run" not in text
    index = read_artifact(out / "report.json").payload
    anchors = [s["anchor"] for s in index["sections"]]
    assert anchors == ["summary", "identification", "reduction", "design", "robust-performance", "export",
                       "learning-elbow", "provenance"]
    figures = {f for s in index["sections"] for f in s["figures"]}
    assert {f"fig-outputs-{link}" for link in LINKS} <= figures and "fig-rms-elbow" in figures
    assert not any("base" in f or "shoulder" in f for f in figures if "rms" in f)   # only elbow simulated


def test_per_link_settings_and_records_reach_the_stages(rig):
    root, out = rig
    elbow = read_artifact(out / "elbow/design/controller.json").provenance["config"]
    base = read_artifact(out / "base/design/controller.json").provenance["config"]
    assert elbow["w1"] == "1/(0.2s+1)" and base["w1"] == "1/(0.09s+1)"
    plant = read_artifact(out / "shoulder/identify/plant.json")
    assert Path(plant.provenance["inputs"]["estimation"]["path"]).name == "shoulder-estimation.csv"
    assert plant.payload["controller"]["kp"] == 2.5
    assert sorted(p.name for p in (out / "base/export").glob("export.*")) == ["export.c", "export.h", "export.json", "export.npz"]
    trials = {p.name for p in (out / "elbow/simulate").glob("trials-*.json")}
    assert trials == {"trials-design.json", "trials-truth.json"}


def test_disabling_a_stage_and_rerunning_into_the_same_directory_removes_its_section(rig, tmp_path):
    root, out = rig
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    assert main(["-q", "run", str(root / "no-simulate.toml"), "--out", str(copy)]) == 0
    stages = read_artifact(copy / "pipeline.json").payload["stages"]
    assert "elbow/simulate" not in {s["name"] for s in stages}
    assert {s["status"] for s in stages} == {"cached"}   # nothing else reran
    assert (copy / "elbow/simulate/trials-design.json").is_file()   # still on disk, not in the report
    text = _text((copy / "report.html").read_text(encoding="utf-8"))
    anchors = [s["anchor"] for s in read_artifact(copy / "report.json").payload["sections"]]
    assert "learning-elbow" not in anchors and "Robust ILC simulation" not in text and "y_d =" not in text
    assert "elbow: closed-loop identification" in text
