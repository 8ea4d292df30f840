import numpy as np
import pytest

import ilcdata
from ilcbase.artifacts import decode_system, read_artifact
from ilcbase.lti import freqresp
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
    (["--omega-check", "1e5:1e-3:3000"], "--omega-check '1e5:1e-3:3000': expected 0 < LOW < HIGH"),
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


@pytest.fixture(scope="module")
def digital(tmp_path_factory):
    out = tmp_path_factory.mktemp("digital") / "controller.json"
    # coarse design and check grids keep the two D-K iterations and the reductions at a few seconds
    return out, main(["-q", "design", PLANT, *WEIGHTS, "--dt", "0.004", "--max-iterations", "2",
                      "--omega", "1e-3:780:120", "--omega-check", "1e-3:780:800", "-o", str(out)])


def test_design_for_the_digital_loop(digital):
    from robust import sampled_loop

    out, code = digital
    assert code == 0
    artifact = read_artifact(out, "controller")
    payload = artifact.payload
    C = decode_system(payload["system"])
    assert payload["dt"] == 0.004 and C.dt == 0.004 and decode_system(payload["full"]).dt == 0.004
    assert artifact.array("omega")[-1] == pytest.approx(np.pi / 0.004)
    # the artifact's peak is the unit-circle peak of an independent sampled-data analysis
    loop = sampled_loop(C, decode_system(payload["plant"]), 0.004, decode_system(payload["w1"]),
                        decode_system(payload["w2"]))
    assert loop.stable and loop.discretization == "discrete"
    assert loop.rp_peak == pytest.approx(payload["mu_peak"], rel=1e-4)
    assert payload["rp_achieved"] is True


def test_a_digital_design_is_exported_and_simulated_as_designed(digital, tmp_path, capsys):
    from ilc import read_trials
    from robust import read_export

    out, _ = digital
    prefix = tmp_path / "export"
    assert main(["-q", "export", str(out), "-o", str(prefix)]) == 0      # no --dt: the design's own
    assert "exported as designed" in capsys.readouterr().out
    exported = read_export(prefix.with_suffix(".json"))
    C = decode_system(read_artifact(out).payload["system"])
    w = np.linspace(0.01, 1.0, 200) * np.pi / 0.004
    np.testing.assert_allclose(freqresp(exported.system, w), freqresp(C, w), rtol=1e-10)
    assert read_artifact(prefix.with_suffix(".json")).payload["sampled"]["nominal"]["stable"] is True
    # at another rate it is refused, and nothing is written
    assert main(["-q", "export", str(out), "--dt", "0.002", "-o", str(tmp_path / "other")]) == EXIT_ERROR
    assert "designed for the digital loop at dt = 0.004 s" in capsys.readouterr().err
    assert not list(tmp_path.glob("other*"))
    trials_path = tmp_path / "trials.json"
    assert main(["-q", "simulate", str(prefix.with_suffix(".json")), "--duration", "4", "--iterations", "30",
                 "-o", str(trials_path)]) == 0
    trials, _ = read_trials(trials_path)
    assert trials.digital and trials.rig is None
    assert trials.rms[-1] == pytest.approx(trials.limit_rms, rel=0.05)


def test_dt_and_continuous_exclude_each_other(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["-q", "design", PLANT, "--dt", "0.004", "--continuous", "-o", str(tmp_path / "c.json")])
    assert exc.value.code == EXIT_ERROR and "not allowed with argument" in capsys.readouterr().err
    assert main(["-q", "design", PLANT, "--dt", "-1", "-o", str(tmp_path / "c.json")]) == EXIT_ERROR
    assert "--dt -1.0: expected a positive sample time" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_the_old_name_of_the_check_grid_is_refused_with_the_new_one(tmp_path, capsys):
    # issue 11, item 7: one name per concept; --omega and --omega-check are the design's two grids
    with pytest.raises(SystemExit) as exc:
        main(["design", PLANT, *WEIGHTS, "--check", "1e-3:1e5:300", "-o", str(tmp_path / "controller.json")])
    assert exc.value.code == 2
    assert "--check was renamed --omega-check (the dense frequency grid LOW:HIGH:N" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_a_check_grid_above_the_nyquist_frequency_is_refused(tmp_path, capsys):
    out = tmp_path / "controller.json"
    assert main(["design", PLANT, *WEIGHTS, "--dt", "0.004", "--omega-check", "1e3:1e5:300", "-o", str(out)]) == 2
    assert "--omega-check '1e3:1e5:300': starts above the Nyquist frequency 785.398 rad/s of --dt 0.004" in capsys.readouterr().err
    assert not out.exists()
