import numpy as np
import pytest

import ilcdata
from ilcbase.artifacts import decode_system, read_artifact
from ilccli.main import EXIT_ERROR, EXIT_RP_NOT_ACHIEVED, main
from robust import check_stabilizing, robust_performance

PLANT = str(ilcdata.path("thesis-g2r.json"))
WEIGHTS = ["--w1", "1/(0.09s+1)", "--w2", "tau=0.01,r0=0.5,rinf=2"]
CONTRACT = ("system", "full", "plant", "w1", "w2", "filter", "mu_peak", "mu_peak_full", "rp_achieved", "history")


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    out = tmp_path_factory.mktemp("design") / "controller.json"
    return out, main(["design", PLANT, *WEIGHTS, "--max-iterations", "3", "-o", str(out)])


def test_design_writes_the_controller_artifact_with_its_history(designed, capfd):
    out, code = designed
    assert code == 0
    artifact = read_artifact(out, "controller")
    payload = artifact.payload
    assert all(key in payload for key in CONTRACT)
    assert len(payload["history"]) == 3 and payload["filter"] is None
    assert [it["index"] for it in payload["history"]] == [1, 2, 3]
    # The artifact's numbers are those of an independent analysis of its controller.
    C, Gn = decode_system(payload["system"]), decode_system(payload["plant"])
    W1, W2 = decode_system(payload["w1"]), decode_system(payload["w2"])
    check_stabilizing(C, Gn)
    again = robust_performance(C, Gn, W1, W2, artifact.array("omega"))
    assert again.peak == pytest.approx(payload["mu_peak"], rel=1e-9)
    assert payload["rp_achieved"] is True and payload["mu_peak"] <= payload["mu_peak_full"] * 1.02
    np.testing.assert_allclose(artifact.array("rp"), again.direct, rtol=1e-9)
    assert decode_system(payload["full"]).nstates == payload["full_order"] >= payload["order"]
    # frequency responses of the used and the full controller (figs. 5.3, 5.4), on the same grid
    w = artifact.array("omega")
    np.testing.assert_allclose(artifact.array("controller")[::300], [complex(C(1j * wk)) for wk in w[::300]],
                               rtol=1e-8)
    full = decode_system(payload["full"])
    np.testing.assert_allclose(artifact.array("controller_full")[::300], [complex(full(1j * wk)) for wk in w[::300]],
                               rtol=1e-8)
    assert artifact.provenance["inputs"]["plant"]["sha256"]


def test_design_reports_progress_per_iteration(tmp_path, capfd):
    assert main(["design", PLANT, *WEIGHTS, "--max-iterations", "2", "-o", str(tmp_path / "c.json")]) == 0
    captured = capfd.readouterr()
    assert "D-K iteration 1: gamma" in captured.err and "D-K iteration 2: gamma" in captured.err
    assert "robust performance achieved: mu = " in captured.out


def test_the_simulate_stage_reads_the_artifact(designed, tmp_path):
    out, _ = designed
    trials = tmp_path / "trials.json"
    assert main(["-q", "simulate", str(out), "--duration", "2", "--iterations", "3", "-o", str(trials)]) == 0
    assert read_artifact(trials, "trials").payload["delta"] == 0.5


def test_robust_performance_not_achieved_is_flagged_and_can_fail_the_run(tmp_path, capsys):
    out = tmp_path / "c.json"
    args = ["-q", "design", PLANT, "--w1", "unity", "--max-iterations", "2", "-o", str(out)]
    assert main(args) == 0
    assert "robust performance NOT achieved: mu = 1.0" in capsys.readouterr().out
    assert read_artifact(out).payload["rp_achieved"] is False
    assert main(args + ["--require-rp"]) == EXIT_RP_NOT_ACHIEVED


@pytest.mark.parametrize("extra, message", [
    (["--check", "1e5:1e-3:3000"], "--check '1e5:1e-3:3000': expected 0 < LOW < HIGH"),
    (["--w2", "tau=0.01,r0=0.5"], "--w2"),
    (["--filter", "-10"], "--filter '-10': a cut-off frequency must be positive"),
])
def test_bad_options_exit_2_with_a_message(tmp_path, capsys, extra, message):
    out = tmp_path / "c.json"
    assert main(["-q", "design", PLANT, *WEIGHTS, *extra, "-o", str(out)]) == EXIT_ERROR
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_missing_plant_file(tmp_path, capsys):
    assert main(["-q", "design", str(tmp_path / "none.json"), "-o", str(tmp_path / "c.json")]) == EXIT_ERROR
    err = capsys.readouterr().err
    assert "NOMINAL.json" in err and "none.json': file not found" in err
