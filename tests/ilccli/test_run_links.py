"""`ilc run` on a rig of one's own: three named links, records of a virtual rig whose plants are
not the thesis's, the report naming what ran; a disabled stage leaves the report.

The records of "base" and "shoulder" come from `ilc init --example` (sysid.VirtualRig:
third-order plants with DC gains 2.5 and 2 deg/V, PD control at 4 ms, 0.02 deg noise); "elbow"
is a rig of this test's own: a third-order link of DC gain 4 deg/V that ran a lead-lag
controller, given to the configuration as text (issue 11, acceptance). The configuration is small
(orders 3-6, two D-K iterations, a 300-point check grid, three trials; "shoulder" stops after
the reduction) so the run checks the mechanism."""

import re
import shutil
from html import unescape
from pathlib import Path

import control
import pytest

from ilcbase.artifacts import read_artifact, write_artifact
from ilccli.init import EXAMPLE_DT
from ilccli.main import main
from robust import parse_tf
from sysid import LTIController, VirtualRig, square_wave, varying_square_wave, write_record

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
stages = ["identify", "reduce"]
[links.elbow]
estimation = "records/elbow-estimation.csv"
validation = "records/elbow-validation.csv"
controller = "{lead_lag}"
truth = "records/elbow-truth.json"
stages = [{elbow}]
[links.elbow.design]
w1 = "1/(0.2s+1)"
[links.elbow.reduce]
method = "truncate"
[identify]
orders = "3:6"
[design]
max_iterations = 2
omega_check = "1e-3:1e5:300"
[export]
formats = "json,c"
[simulate]
amplitude = 20.0
frequency = 0.6
duration = 6.0
iterations = 3
"""
# lead (0.05s+1)/(0.005s+1) and lag (0.5s+1)/(2.5s+1): on the elbow's plant a crossover near
# 4.5 rad/s with 110 deg of phase margin, settled within 1.5 s of a step
LEAD_LAG = "2(0.05s+1)(0.5s+1)/((0.005s+1)(2.5s+1))"
# The elbow's nominal is a balanced truncation: the indirect recovery (4.1) leaves the lead-lag's
# poles and zeros in G as near-cancelling pairs, and BSPA to order 3 of that G has a lightly
# damped zero pair near 140 rad/s that the design cancels; the true plant is then outside W2
# there (relative error ~8 |W2|) and the truth run is refused as unstable (exit 2).
ALL = '"identify", "reduce", "design", "analyze", "export", "simulate"'
WITHOUT_SIMULATE = '"identify", "reduce", "design", "analyze", "export"'


def _text(html: str) -> str:
    """The report's words: no SVG, no markup, and not the provenance's dump of every configuration key."""
    html = re.sub(r"<svg.*?</svg>", "", html, flags=re.S)
    html = html[:html.index('id="provenance"')]
    return re.sub(r"\s+", " ", unescape(re.sub(r"<[^>]+>", " ", html)))


def _elbow_rig(records: Path) -> None:
    """The elbow's records and truth: a real pole at 3 rad/s and a pair at 50 rad/s (zeta 0.6),
    DC gain 4 deg/V, under the lead-lag at 4 ms; they replace those of `ilc init --example`."""
    plant = control.tf([4.0 * 3.0 * 50.0**2], [1.0, 3.0]) * control.tf([1.0], [1.0, 60.0, 50.0**2])
    rig = VirtualRig(plant, LTIController(parse_tf(LEAD_LAG), "tustin", text=LEAD_LAG), dt=EXAMPLE_DT,
                     noise_std=0.02, seed=300)
    _, square = square_wave(8.0, EXAMPLE_DT)
    _, varying = varying_square_wave(8.0, EXAMPLE_DT, rig.settling_time(swing=30.0), seed=301)
    for kind, setpoint in (("estimation", square), ("validation", varying)):
        write_record(records / f"elbow-{kind}.csv", rig.run(setpoint, name=f"elbow-{kind}.csv"))
    write_artifact(records / "elbow-truth.json", "model", {"name": "elbow plant (virtual rig truth)", "role": "plant",
                                                            "system": plant})


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    root = tmp_path_factory.mktemp("rig")
    assert main(["-q", "init", str(root), "--example", "--links", ",".join(LINKS)]) == 0
    _elbow_rig(root / "records")
    config = CONFIG.replace("{lead_lag}", LEAD_LAG)
    (root / "fast.toml").write_text(config.replace("{elbow}", ALL))
    (root / "no-simulate.toml").write_text(config.replace("{elbow}", WITHOUT_SIMULATE))
    out = root / "out"
    assert main(["-q", "run", str(root / "fast.toml"), "--out", str(out)]) == 0
    return root, out


def test_the_report_names_the_links_records_and_reference_and_has_no_thesis_text(rig):
    root, out = rig
    text = _text((out / "report.html").read_text(encoding="utf-8"))
    for link in LINKS:
        assert f"{link}-estimation.csv" in text and f"{link}-validation.csv" in text
        assert f"{link}: order sweep of the selected fit" in text
    assert "y_d = 20 sin(0.6 t) deg over 6 s" in text
    assert "elbow-truth.json" in text
    # the summary's table and the identification's text name the controller the elbow's rig ran
    assert f"elbow elbow-estimation.csv elbow-validation.csv {LEAD_LAG} (tustin)" in text
    said = f"controller during the experiments LTI C(s) = {LEAD_LAG}, tustin at the rig's sample time"
    assert re.search(r"elbow: records [^;]*; " + re.escape(said), text)
    found = [m for m in THESIS_MARKERS if m in text]
    assert not found, f"thesis-case text in a report of one's own rig: {found}"
    assert "Thesis vs this run" not in text
    index = read_artifact(out / "report.json").payload
    anchors = [s["anchor"] for s in index["sections"]]
    assert anchors == ["summary", "identification", "reduction", "design", "robust-performance",
                       "digital-base", "digital-elbow", "learning-elbow", "provenance"]   # the shoulder stops at reduce
    figures = {f for s in index["sections"] for f in s["figures"]}
    assert {f"fig-outputs-{link}" for link in LINKS} <= figures and "fig-rms-elbow" in figures
    assert not any("base" in f or "shoulder" in f for f in figures if "rms" in f)   # only elbow simulated
    # the shoulder stopped after the reduction: its identification and reduction only
    assert {f for f in figures if f.endswith("-shoulder")} == {"fig-outputs-shoulder", "fig-bode-shoulder"}


def test_per_link_settings_and_records_reach_the_stages(rig):
    root, out = rig
    elbow = read_artifact(out / "elbow/design/controller.json").provenance["config"]
    base = read_artifact(out / "base/design/controller.json").provenance["config"]
    assert elbow["w1"] == "1/(0.2s+1)" and base["w1"] == "1/(0.09s+1)"
    plant = read_artifact(out / "shoulder/identify/plant.json")
    assert Path(plant.provenance["inputs"]["estimation"]["path"]).name == "shoulder-estimation.csv"
    assert plant.payload["controller"]["kp"] == 2.5
    # the elbow's lead-lag reached the indirect recovery (4.1) as the LTI controller it is
    elbow_plant = read_artifact(out / "elbow/identify/plant.json").payload["controller"]
    assert elbow_plant["type"] == "lti" and elbow_plant["text"] == LEAD_LAG
    assert sorted(p.name for p in (out / "base/export").glob("export.*")) == ["export.c", "export.h", "export.json", "export.npz"]
    trials = {p.name for p in (out / "elbow/simulate").glob("trials-*.json")}
    assert trials == {"trials-design.json", "trials-truth.json", "trials-rig.json"}
    # the export is what is simulated; the rig run adds the default rig effects of [simulate]
    rig_run = read_artifact(out / "elbow/simulate/trials-rig.json").payload
    assert rig_run["export"] and rig_run["trials"]["rig"]["quantization"] == 0.01
    assert rig_run["trials"]["rig"]["noise"] == 0.02 and rig_run["trials"]["rig"]["saturation"] == 10.0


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
    assert "elbow: order sweep of the selected fit" in text
