import numpy as np
import pytest

import ilcdata
from ilc import read_trials, robust_ilc, sine_reference
from ilcbase.artifacts import read_artifact, write_artifact
from ilccli.main import main

BARE = ["--plant", str(ilcdata.path("thesis-g2r.json")), "--w2", "tau=0.01,r0=0.5,rinf=2", "--w1", "1/(0.09s+1)"]
SHORT = ["--duration", "2", "--iterations", "4"]


def test_bare_controller_model_with_plant_and_weights(tmp_path, capsys):
    out = tmp_path / "trials.json"
    code = main(["-q", "simulate", str(ilcdata.path("thesis-controller.json")), *BARE, *SHORT, "-o", str(out)])
    assert code == 0
    trials, mc = read_trials(out)
    assert mc is None and trials.iterations == 4
    # the same run through the API
    Gn, W2 = ilcdata.load_model("thesis-g2r"), ilcdata.load_model("thesis-w2")
    _, yd = sine_reference(duration=2.0)
    api = robust_ilc((1 + 0.5 * W2) * Gn, ilcdata.load_model("thesis-controller"), ilcdata.load_model("thesis-w1"),
                     yd, 0.004, 4)
    np.testing.assert_allclose(trials.rms, api.rms, rtol=1e-12)
    assert "RMS error" in capsys.readouterr().out


def test_controller_artifact_carries_plant_and_weights(tmp_path):
    controller = tmp_path / "controller.json"
    payload = {"system": ilcdata.load_model("thesis-controller"), "plant": ilcdata.load_model("thesis-g2r"),
               "w1": ilcdata.load_model("thesis-w1"), "w2": ilcdata.load_model("thesis-w2"),
               "filter": ilcdata.load_model("thesis-filter")}
    write_artifact(controller, "controller", payload)
    out = tmp_path / "trials.json"
    assert main(["-q", "simulate", str(controller), *SHORT, "--monte-carlo", "3", "-o", str(out)]) == 0
    trials, mc = read_trials(out)
    assert trials.systems["filter"] is not None and mc.rms.shape == (3, 4)
    assert read_artifact(out).provenance["inputs"]["controller"]["sha256"]


def test_truth_plant(tmp_path):
    out = tmp_path / "trials.json"
    args = ["-q", "simulate", str(ilcdata.path("thesis-controller.json")), *BARE, *SHORT,
            "--truth", str(ilcdata.path("thesis-g2.json")), "-o", str(out)]
    assert main(args) == 0
    trials, _ = read_trials(out)
    assert trials.systems["plant"].poles().size == 5  # (4.5) is of order 5


@pytest.mark.parametrize("drop, option", [(0, "--plant"), (2, "--w2"), (4, "--w1")])
def test_bare_model_without_plant_or_weights_exits_2(tmp_path, capsys, drop, option):
    args = BARE[:drop] + BARE[drop + 2:]
    out = tmp_path / "trials.json"
    assert main(["simulate", str(ilcdata.path("thesis-controller.json")), *args, *SHORT, "-o", str(out)]) == 2
    assert f"give {option}" in capsys.readouterr().err
    assert not out.exists()


def test_bad_values_exit_2_without_artifact(tmp_path, capsys):
    out = tmp_path / "trials.json"
    controller = str(ilcdata.path("thesis-controller.json"))
    assert main(["simulate", controller, *BARE, *SHORT, "--delta", "2", "-o", str(out)]) == 2
    assert "'delta' = 2.0 is outside the uncertainty set" in capsys.readouterr().err
    assert main(["simulate", controller, *BARE, *SHORT, "--dt", "0", "-o", str(out)]) == 2
    assert "'dt' = 0.0" in capsys.readouterr().err
    assert main(["simulate", controller, *BARE[:4], "--w1", "1/(s-1)", *SHORT, "-o", str(out)]) == 2
    assert "--w1 has poles" in capsys.readouterr().err
    assert main(["simulate", str(tmp_path / "missing.json"), *BARE, "-o", str(out)]) == 2
    assert "file not found" in capsys.readouterr().err
    assert main(["simulate", controller, *BARE, "--truth", str(tmp_path / "g.json"), "-o", str(out)]) == 2
    assert "--truth '" in capsys.readouterr().err
    assert not out.exists()


def test_filter_option_text_file_and_none(tmp_path):
    out = tmp_path / "trials.json"
    controller = str(ilcdata.path("thesis-controller.json"))
    assert main(["-q", "simulate", controller, *BARE, *SHORT, "--filter", "10/(s+10)", "-o", str(out)]) == 0
    with_text, _ = read_trials(out)
    assert main(["-q", "simulate", controller, *BARE, *SHORT, "--filter", str(ilcdata.path("thesis-filter.json")),
                 "--hold", "foh", "-o", str(out)]) == 0
    with_file, _ = read_trials(out)
    assert with_file.hold == "foh" and with_file.systems["filter"].dcgain() == pytest.approx(1.0)
    assert main(["-q", "simulate", controller, *BARE, *SHORT, "--filter", "none", "-o", str(out)]) == 0
    without, _ = read_trials(out)
    assert without.systems["filter"] is None and not np.allclose(without.rms, with_text.rms)
    # a number is a cut-off in rad/s, as in `ilc analyze --filter 10` and `ilc design --filter 10`
    assert main(["-q", "simulate", controller, *BARE, *SHORT, "--filter", "10", "-o", str(out)]) == 0
    with_cutoff, _ = read_trials(out)
    np.testing.assert_allclose(with_cutoff.rms, with_text.rms, rtol=1e-12)


@pytest.fixture(scope="module")
def export_path(tmp_path_factory):
    prefix = tmp_path_factory.mktemp("export") / "thesis"
    assert main(["-q", "export", str(ilcdata.path("thesis-controller.json")), "--dt", "0.004", "--plant",
                 str(ilcdata.path("thesis-g2r.json")), "--w1", "thesis", "--w2", "tau=0.01,r0=0.5,rinf=2",
                 "--format", "json", "-o", str(prefix)]) == 0
    return prefix.with_suffix(".json")


def test_an_export_is_simulated_in_its_digital_loop(tmp_path, export_path):
    from robust import read_export, read_learning

    out = tmp_path / "trials.json"
    assert main(["-q", "simulate", str(export_path), *SHORT, "-o", str(out)]) == 0
    trials, _ = read_trials(out)
    assert trials.digital and trials.dt == 0.004 and trials.rig is None
    # the same run through the API, with the export's sections and learning law
    Gn, W2 = ilcdata.load_model("thesis-g2r"), ilcdata.load_model("thesis-w2")
    _, yd = sine_reference(duration=2.0)
    api = robust_ilc((1 + 0.5 * W2) * Gn, read_export(export_path).implementation, read_learning(export_path),
                     yd, 0.004, 4)
    np.testing.assert_allclose(trials.rms, api.rms, rtol=1e-12)
    np.testing.assert_allclose(trials.limit_error, api.limit_error, rtol=1e-12)
    assert read_artifact(out).payload["export"] is True


def test_the_monte_carlo_set_of_an_export(tmp_path, export_path, capsys):
    """A Tustin export of a continuous design draws in the continuous set by default; --uncertainty
    sampled draws in the set of a design at the export's rate; a controller artifact has no such set."""
    runs = {}
    for name, extra in (("default", []), ("sampled", ["--uncertainty", "sampled"])):
        out = tmp_path / f"trials-{name}.json"
        assert main(["-q", "simulate", str(export_path), *SHORT, "--monte-carlo", "2", *extra, "-o", str(out)]) == 0
        runs[name] = read_artifact(out).payload["monte_carlo"]
    assert runs["default"]["uncertainty"] == "continuous" and runs["sampled"]["uncertainty"] == "sampled"
    out = tmp_path / "refused.json"
    capsys.readouterr()
    assert main(["simulate", str(ilcdata.path("thesis-controller.json")), *BARE, *SHORT, "--monte-carlo", "2",
                 "--uncertainty", "sampled", "-o", str(out)]) == 2
    assert "--uncertainty sampled: expected an export artifact" in capsys.readouterr().err and not out.exists()


def test_rig_effects_are_recorded(tmp_path, export_path, capsys):
    out = tmp_path / "trials.json"
    assert main(["-q", "simulate", str(export_path), *SHORT, "--quantization", "0.01", "--noise", "0.02",
                 "--saturation", "10", "--seed", "3", "-o", str(out)]) == 0
    trials, _ = read_trials(out)
    assert trials.rig.to_dict() == {"quantization": 0.01, "noise": 0.02, "saturation": 10.0, "seed": 3}
    assert trials.saturated.shape == (4,) and np.max(np.abs(trials.inputs)) <= 10.0
    assert "rig effects: quantization 0.01, noise 0.02, saturation 10" in capsys.readouterr().out


@pytest.mark.parametrize("extra, message", [
    (["--iterations", "1e9"], "'iterations' = 1000000000 trials of 501 samples need about"),
    (["--dt", "30"], "--dt 30: '"),
])
def test_sizes_are_refused_before_any_work(tmp_path, capsys, export_path, extra, message):
    out = tmp_path / "trials.json"
    assert main(["simulate", str(export_path), "--duration", "2", *extra, "-o", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_a_count_that_is_not_whole_is_an_option_error(tmp_path, capsys, export_path):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", str(export_path), "--iterations", "2.5", "-o", str(tmp_path / "trials.json")])
    assert exc.value.code == 2 and "--iterations '2.5': expected a whole number >= 1" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_a_long_sample_time_and_a_long_reference_period(tmp_path, capsys):
    out = tmp_path / "trials.json"
    controller = str(ilcdata.path("thesis-controller.json"))
    assert main(["simulate", controller, *BARE, "--dt", "30", "-o", str(out)]) == 2
    assert "--dt 30 s leaves 2 samples in a 20 s trial; expected at least 20" in capsys.readouterr().err
    assert main(["-q", "simulate", controller, *BARE, *SHORT, "--frequency", "0.01", "-o", str(out)]) == 0
    assert "warning: the trial (2 s) is shorter than half a period of the reference (314.2 s" in capsys.readouterr().err
    assert main(["simulate", controller, *BARE, *SHORT, "--saturation", "10", "-o", str(tmp_path / "x.json")]) == 2
    assert "effects of the digital loop" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()


def _write_reference(path, t, yd, header="t,y_d,note"):
    rows = [header] + [f"{float(a)!r},{float(b)!r},x" for a, b in zip(t, yd)]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_a_reference_file_gives_the_trials_of_the_sine_it_holds(tmp_path):
    """--reference of the sine's own samples (repr keeps every bit) is the --frequency run."""
    t, yd = sine_reference(100.0, 0.1571, 2.0, 0.004)
    reference = _write_reference(tmp_path / "yd.csv", t, yd)
    controller = str(ilcdata.path("thesis-controller.json"))
    sine, from_file = tmp_path / "sine.json", tmp_path / "file.json"
    assert main(["-q", "simulate", controller, *BARE, *SHORT, "-o", str(sine)]) == 0
    assert main(["-q", "simulate", controller, *BARE, "--iterations", "4", "--reference", str(reference),
                 "-o", str(from_file)]) == 0
    a, b = read_trials(sine)[0], read_trials(from_file)[0]
    np.testing.assert_array_equal(b.reference, yd)
    np.testing.assert_allclose(b.rms, a.rms, rtol=1e-12)
    artifact = read_artifact(from_file)
    assert artifact.payload["reference"] == {"file": str(reference), "samples": t.size, "dt": 0.004}
    assert read_artifact(sine).payload["reference"] == {"sine": {"amplitude": 100.0, "frequency": 0.1571,
                                                                 "duration": 2.0}}
    assert artifact.provenance["inputs"]["reference"]["sha256"]


def test_a_reference_of_ones_own_sets_the_sample_time(tmp_path):
    """A smooth point-to-point move sampled at 5 ms: the trials run at the file's step."""
    dt = 0.005
    t = np.arange(301) * dt
    s = t / t[-1]
    yd = 30.0 * s**3 * (10 - 15 * s + 6 * s**2)   # quintic rest-to-rest move, 0 -> 30 deg
    reference = _write_reference(tmp_path / "move.csv", t, yd)
    out = tmp_path / "trials.json"
    controller = str(ilcdata.path("thesis-controller.json"))
    assert main(["-q", "simulate", controller, *BARE, "--iterations", "3", "--reference", str(reference),
                 "-o", str(out)]) == 0
    trials = read_trials(out)[0]
    assert trials.dt == dt and trials.errors.shape == (3, 301)
    np.testing.assert_array_equal(trials.reference, yd)


@pytest.mark.parametrize("rows, extra, message", [
    ("time,y_d\n0,0\n0.004,1\n", [], "no column 't'; the header has time, y_d"),
    ("t,y_d\n0,0\n0.004,a\n", [], "line 3, column 'y_d': 'a' is not a number"),
    ("t,y_d\n0,0\n0.004\n", [], "line 3 has 1 fields; expected 2"),
    ("t,y_d\n0.1,0\n0.104,1\n0.108,2\n", [], "t starts at 0.1 s"),
    ("t,y_d\n0,0\n0.004,1\n0.009,2\n0.012,3\n", [], "the step from t = 0.004 s (line 3) is 0.005 s"),
    ("t,y_d\n0,0\n0.004,1\n0.008,nan\n", [], "non-finite values"),
    ("t,y_d\n" + "".join(f"{k * 0.004!r},{k}\n" for k in range(30)), ["--dt", "0.002"],
     "sampled every 0.004 s; the trials run at dt = 0.002 s, and the reference is not resampled"),
    ("t,y_d\n" + "".join(f"{k * 0.004!r},{k}\n" for k in range(10)), [], "leaves 10 samples in --reference"),
    ("t,y_d\n" + "".join(f"{k * 0.004!r},{k}\n" for k in range(30)), ["--frequency", "1"],
     "--frequency describe the sine it replaces: give one or the other"),
])
def test_a_bad_reference_file_exits_2_naming_the_file(tmp_path, capsys, rows, extra, message):
    reference = tmp_path / "yd.csv"
    reference.write_text(rows)
    out = tmp_path / "trials.json"
    code = main(["simulate", str(ilcdata.path("thesis-controller.json")), *BARE, "--iterations", "2",
                 "--reference", str(reference), *extra, "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and message in err, err
    assert not out.exists()


def test_the_old_name_of_the_reference_frequency_is_refused_with_the_new_one(tmp_path, capsys):
    # issue 11, item 7: --omega is a frequency grid LOW:HIGH:N in every command
    with pytest.raises(SystemExit) as exc:
        main(["simulate", str(ilcdata.path("thesis-controller.json")), *BARE, "--omega", "0.2",
              "-o", str(tmp_path / "trials.json")])
    assert exc.value.code == 2
    assert "--omega was renamed --frequency (the sine reference's frequency in rad/s" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
