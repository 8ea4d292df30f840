"""The arm case (issue 14): `ilc run` on an [arm] table end to end, the subcommands' dispatch on
multi-channel input, and the errors of inputs a multi-channel path cannot take.

The run uses a tiny configuration (one order, one D-K iteration per design, two trials, two
random arms, no adaptive ILC): it checks the mechanism, the artifacts and the report section, not
the arm's figures (benchmarks/bench_arm.py and the shipped case measure those). Both designs'
D-K iterations (about 4-5 s of CPU each) and the report's figures are most of its time; it is the
only test that runs the whole arm path, once (about 20 s of CPU).
"""

from pathlib import Path

import numpy as np
import pytest

import ilcdata
from ilcbase.artifacts import read_artifact
from ilccli.configuration import load_config
from ilccli.main import build_parser, main
from ilccli.mimo import IDENTIFY_SISO_ONLY, SIMULATE_SISO_ONLY
from ilcbase.errors import ConfigError

TINY = """
[case]
name = "tiny-arm"
[analyze]
thesis_controller = false
[arm]
enabled = true
orders = "3:3"
max_iterations = 1
omega_check = "1e-2:785:60"
iterations = 2
arms = 2
formats = "json,c"
designs = ["decentralized", "mimo"]
"""


@pytest.fixture(scope="module")
def arm_case(tmp_path_factory):
    root = tmp_path_factory.mktemp("arm")
    config = root / "tiny-arm.toml"
    config.write_text(TINY)
    out = root / "case"
    assert main(["-q", "run", str(config), "--out", str(out), "--jobs", "1"]) == 0
    return config, out


def _pipeline(out):
    return {s["name"]: s for s in read_artifact(out / "pipeline.json").payload["stages"]}


def test_arm_run_writes_every_stage_and_the_report_section(arm_case):
    _, out = arm_case
    stages = _pipeline(out)
    assert [n for n in stages if n.startswith("arm/")] == [
        "arm/identify", "arm/linearize", "arm/design", "arm/export", "arm/simulate", "arm/mimo-design",
        "arm/mimo-export", "arm/mimo-simulate", "arm/study"]
    plant = read_artifact(out / "arm/identify/plant.json", "plant").payload
    assert plant["mimo"] and plant["channels"] == 2 and plant["route"] == "direct"
    lin = read_artifact(out / "arm/linearize/linearization.json", "model")
    # the identified diagonal is within issue 14's 2 dB of the linearization over 0.1-30 rad/s
    assert lin.payload["error_db"]["G11"] < 2 and lin.payload["error_db"]["G22"] < 2
    assert lin.array("identified").shape == lin.array("linearization").shape == (lin.array("omega").size, 2, 2)
    export = read_artifact(out / "arm/export/export.json", "export").payload
    assert set(export["checks"]) == {"nominal", "truth"}
    assert all(c["stable"] and c["max_pole"] < 1 for c in export["checks"].values())
    assert [j["file"] for j in export["joints"]] == ["export-joint1.json", "export-joint2.json"]
    for joint in (1, 2):   # the C of each joint, with its own identifiers
        assert f"arm_controller_joint{joint}_step" in (out / f"arm/export/export-joint{joint}.c").read_text()
    mimo = read_artifact(out / "arm/mimo-export/export.json", "export").payload
    assert mimo["structure"] == "mimo" and all(c["stable"] for c in mimo["checks"].values())
    assert "arm_controller_step" in (out / "arm/mimo-export/export-mimo.c").read_text()   # one 2-in/2-out step
    for stage in ("simulate", "mimo-simulate"):
        trials = read_artifact(out / f"arm/{stage}/trials.json", "trials").payload["arm"]
        rms = np.asarray(trials["rms"])
        assert rms.shape == (2, 2) and np.all(rms[1] < rms[0])   # learning lowers both joints' error
    study = read_artifact(out / "arm/study/study.json", "trials").payload
    assert study["arms"] == 2 and 0 <= study["fraction"] <= 1
    section = next(s for s in read_artifact(out / "report.json").payload["sections"] if s["title"].startswith("The 2-DOF"))
    assert {"arm-bode-diagonal", "arm-coupling-ratio", "arm-coupling-rga", "arm-mu", "fig-arm-rms",
            "fig-arm-tool"} <= set(section["figures"])
    assert {"arm-fit", "arm-coupled", "arm-trials", "arm-time"} <= set(section["tables"])


def test_arm_rerun_is_cached(arm_case):
    config, out = arm_case
    assert main(["-q", "run", str(config), "--out", str(out), "--jobs", "1"]) == 0
    assert {s["status"] for n, s in _pipeline(out).items() if n.startswith("arm/")} == {"cached"}


def test_arm_trials_run_the_exported_joint_controllers(arm_case, tmp_path):
    """`ilc simulate` of the arm export reruns the same trials (it reads each joint's export)."""
    _, out = arm_case
    path = tmp_path / "again.json"
    assert main(["-q", "simulate", str(out / "arm/export/export.json"), "--iterations", "2", "--quantization",
                 "0.01", "--saturation", "10", "-o", str(path)]) == 0
    again = read_artifact(path, "trials").payload["arm"]["rms"]
    first = read_artifact(out / "arm/simulate/trials.json", "trials").payload["arm"]["rms"]
    np.testing.assert_array_equal(again, first)


@pytest.mark.parametrize("option", [["--monte-carlo", "5"], ["--truth", "x.json"], ["--amplitude", "50"]])
def test_arm_simulate_refuses_single_channel_options(arm_case, capsys, option):
    _, out = arm_case
    assert main(["simulate", str(out / "arm/export/export.json"), *option]) == 2
    assert f"'{option[0]}' applies to a single-channel controller" in capsys.readouterr().err


@pytest.mark.parametrize("option, message", [
    (["--w2", "cover"], "'--w2 cover' applies to a single-channel design"),
    (["--filter", "10"], "'--filter' applies to a single-channel design"),
    (["--continuous"], "is made for the digital loop"),
    (["--dt", "0.002"], "design at --dt 0.004"),
])
def test_arm_design_refuses_what_the_decentralized_design_cannot_take(arm_case, capsys, tmp_path, option, message):
    _, out = arm_case
    assert main(["design", str(out / "arm/identify/plant.json"), *option, "-o", str(tmp_path / "c.json")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "c.json").exists()


def test_structure_needs_a_multi_channel_plant(capsys, tmp_path):
    assert main(["design", str(ilcdata.path("thesis-g2r.json")), "--structure", "mimo",
                 "-o", str(tmp_path / "c.json")]) == 2
    assert "'--structure' applies to a multi-channel plant" in capsys.readouterr().err


def test_simulate_arms_needs_an_arm_export(capsys):
    assert main(["simulate", str(ilcdata.path("thesis-controller.json")), "--arms", "3"]) == 2
    assert "'--arms' runs random arms with an arm export" in capsys.readouterr().err


def test_simulate_jobs_needs_arms(capsys):
    assert main(["simulate", str(ilcdata.path("thesis-controller.json")), "--jobs", "2"]) == 2
    assert "'--jobs' sets the processes of --arms" in capsys.readouterr().err


ARM_SQUARE, ARM_VARYING = ilcdata.path("arm-square.csv"), ilcdata.path("arm-varying.csv")


@pytest.mark.parametrize("argv, message", [
    ([str(ARM_SQUARE), "--validate", str(ARM_VARYING), "--controller", "1,0.1,30"],
     "'--controller' applies to a single-channel record"),
    ([str(ARM_SQUARE), "--validate", str(ARM_VARYING), "--bootstrap", "3"], "'--bootstrap' applies to a single-channel"),
    ([str(ARM_SQUARE), "--validate", str(ARM_VARYING), "--route", "projection"],
     "'--route' 'projection' is not available for a multi-channel record"),
    ([str(ARM_SQUARE), "--validate", str(ilcdata.path("link2-varying.csv"))],
     "has 1 channel(s), the estimation record"),
    ([str(ilcdata.path("link2-square.csv")), "--validate", str(ARM_VARYING)],
     "is multi-channel (r1, r2, ...), the estimation record"),
    ([str(ilcdata.path("link2-square.csv")), "--validate", str(ilcdata.path("link2-varying.csv")), "--integrators",
      "diagonal"], "'--integrators' applies to multi-channel records"),
])
def test_identify_refuses_mixed_or_single_channel_options(capsys, tmp_path, argv, message):
    output = tmp_path / "plant.json"
    assert main(["identify", *argv, "--orders", "3:3", "-o", str(output)]) == 2
    assert message in capsys.readouterr().err
    assert not output.exists()


def test_identify_names_a_record_with_a_missing_column(tmp_path, capsys):
    lines = ARM_SQUARE.read_text().splitlines()
    header = lines[0].split(",")
    keep = [i for i, h in enumerate(header) if h.strip() != "y2"]
    bad = tmp_path / "arm-bad.csv"
    bad.write_text("\n".join(",".join(line.split(",")[i] for i in keep) for line in lines[:300]) + "\n")
    assert main(["identify", str(bad), "--validate", str(ARM_VARYING), "--orders", "3:3",
                 "-o", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err
    assert "arm-bad.csv" in err and not (tmp_path / "p.json").exists()


@pytest.mark.parametrize("command, table", [("identify", IDENTIFY_SISO_ONLY), ("simulate", SIMULATE_SISO_ONLY)])
def test_single_channel_option_tables_hold_the_parsers_defaults(command, table):
    """A changed default would make the multi-channel path refuse a command that gives no option."""
    parser = build_parser()
    argv = {"identify": ["identify", "a.csv", "--validate", "b.csv"], "simulate": ["simulate", "e.json"]}[command]
    args = parser.parse_args(argv)
    assert {key: getattr(args, key) for key in table} == table


@pytest.mark.parametrize("text, message", [
    ('[arm]\nenabled = true\nestimation = "ilcdata:link2-square.csv"', "'arm.estimation'"),
    ('[arm]\nenabled = true\nw2 = "cover"', "'arm.w2' = 'cover'"),
    ('[arm]\nenabled = true\narms = -1', "'arm.arms' = -1"),
    ('[arm]\nenabled = true\nroute = "projection"', "'arm.route' = 'projection'"),
    ('[arm]\nenabled = true\nformats = "c"', "formats including \"json\""),
    ('[arm]\nenabled = true\ndesigns = ["mimo", "mimo"]', "'arm.designs'"),
    ('[arm]\nenabled = true\ndesigns = []', "'arm.designs'"),
])
def test_arm_table_is_checked(tmp_path, text, message):
    path = tmp_path / "case.toml"
    path.write_text(text + "\n")
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace("[", r"\[")):
        load_config(path, weights=False)


def test_shipped_arm_case_loads_with_the_defaults():
    config = load_config("arm")
    arm = config["arm"]
    assert arm["enabled"] and arm["arms"] == 200 and arm["iterations"] == 30 and arm["dt"] == 0.004
    assert arm["designs"] == ["decentralized", "mimo"]
    assert Path(arm["estimation"]).is_file() and not config["links"]
    # the thesis case has no arm stages
    assert not load_config(None, weights=False)["arm"]["enabled"]


def test_arm_export_refuses_a_coupled_loop_the_truth_destabilizes(arm_case, tmp_path, capsys):
    """A truth with 30x the arm's gain: the coupled loop is unstable, exit 3, no file written;
    --force writes the files and the artifact says it was forced."""
    from ilcbase.artifacts import decode_system, encode_system, write_artifact

    _, out = arm_case
    lin = read_artifact(out / "arm/linearize/linearization.json", "model").payload
    truth = write_artifact(tmp_path / "loud.json", "model", {"system": encode_system(30 * decode_system(lin["system"]))})
    prefix = tmp_path / "export"
    argv = ["export", str(out / "arm/design/controller.json"), "--truth", str(truth), "--format", "json",
            "-o", str(prefix)]
    assert main(argv) == 3
    assert "destabilizes the coupled sampled-data loop with the truth plant" in capsys.readouterr().err
    assert not list(tmp_path.glob("export*"))
    assert main([*argv, "--force"]) == 0
    forced = read_artifact(prefix.with_suffix(".json"), "export").payload
    assert forced["forced"] and not forced["checks"]["truth"]["stable"] and forced["checks"]["nominal"]["stable"]
