import numpy as np
import pytest

import ilcdata
from ilcbase.artifacts import read_artifact, write_artifact
from ilcbase.lti import freqresp
from ilccli.export import EXIT_UNSTABLE
from ilccli.main import EXIT_ERROR, main
from robust import read_export, read_mat


def test_export_writes_every_format_and_reads_back(tmp_path, capsys):
    prefix = tmp_path / "link2"
    code = main(["-q", "export", str(ilcdata.path("thesis-controller.json")), "--dt", "0.004", "--prewarp", "8.1",
                 "-o", str(prefix)])
    assert code == 0
    assert {p.name for p in tmp_path.iterdir()} == {"link2.json", "link2.mat", "link2.h", "link2.c"}
    exported = read_export(prefix.with_suffix(".json"))
    _, Cd, sos = read_mat(prefix.with_suffix(".mat"))
    w = np.logspace(-2, np.log10(np.pi / 0.004), 100)
    np.testing.assert_allclose(freqresp(Cd, w), freqresp(exported.system, w), rtol=1e-10)
    np.testing.assert_array_equal(sos, exported.sos)
    assert exported.prewarp == 8.1 and exported.dt == 0.004
    assert "ilc_controller_step" in prefix.with_suffix(".h").read_text()
    assert "2 second-order sections" in capsys.readouterr().out


def test_only_the_requested_formats(tmp_path):
    prefix = tmp_path / "c"
    assert main(["-q", "export", str(ilcdata.path("thesis-controller.json")), "--dt", "0.004", "--format", "c",
                 "--name", "link2", "-o", str(prefix)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.c", "c.h"]
    assert "link2_step" in prefix.with_suffix(".c").read_text()


@pytest.mark.parametrize("extra, message", [
    (["--dt", "0"], "'dt': expected a positive sample time"),
    (["--dt", "0.004", "--format", "json,pdf"], "'format': unknown ['pdf']"),
    (["--dt", "0.004", "--prewarp", "1000"], "'prewarp': expected a frequency in (0, 785.398)"),
])
def test_bad_options_exit_2(tmp_path, capsys, extra, message):
    assert main(["-q", "export", str(ilcdata.path("thesis-controller.json")), *extra, "-o", str(tmp_path / "x")]) == EXIT_ERROR
    assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_an_artifact_of_another_kind_is_refused(tmp_path, capsys):
    nominal = write_artifact(tmp_path / "nominal.json", "nominal", {"system": ilcdata.load_model("thesis-g2r")})
    assert main(["-q", "export", str(nominal), "--dt", "0.004", "-o", str(tmp_path / "x")]) == EXIT_ERROR
    assert "holds a 'nominal'; expected 'controller' or 'model'" in capsys.readouterr().err
    assert not list(tmp_path.glob("x.*"))


THESIS = ["--plant", str(ilcdata.path("thesis-g2r.json")), "--truth", str(ilcdata.path("thesis-g2.json")),
          "--w1", "thesis", "--w2", "tau=0.01,r0=0.5,rinf=2"]


def _snapshot(directory):
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in directory.iterdir()}


def test_export_records_the_sampled_data_figures_and_the_learning_law(tmp_path, capsys):
    from robust import read_checks, read_learning, sampled_loop

    prefix = tmp_path / "thesis"
    assert main(["-q", "export", str(ilcdata.path("thesis-controller.json")), "--dt", "0.004", *THESIS,
                 "-o", str(prefix)]) == 0
    checks = read_checks(prefix.with_suffix(".json"))
    C, G = ilcdata.load_model("thesis-controller"), ilcdata.load_model("thesis-g2")
    again = sampled_loop(C, G, 0.004, ilcdata.load_model("thesis-w1"), ilcdata.load_model("thesis-w2"))
    assert checks["truth"].summary() == again.summary()
    assert checks["truth"].gain_margin == pytest.approx(27.7, rel=0.02)   # issue 9
    assert set(checks) == {"nominal", "truth"} and checks["nominal"].stable
    assert read_learning(prefix.with_suffix(".json")).dt == 0.004
    out = capsys.readouterr().out
    assert "sampled-data loop with the truth plant: stable" in out and "gain margin 27.69 at 478.5 rad/s" in out


@pytest.fixture
def continuous_design(tmp_path, thesis_design):
    """Today's continuous thesis-problem design as a controller artifact."""
    design, _ = thesis_design
    path = tmp_path / "controller.json"
    write_artifact(path, "controller", {"system": design.controller, "plant": design.plant, "w1": design.W1,
                                        "w2": design.W2, "filter": None})
    return path


def test_the_continuous_design_is_refused_at_4_ms(tmp_path, capsys, continuous_design):
    # Issue 9 acceptance: exported at 4 ms it destabilizes the loop it was designed for.
    before = _snapshot(tmp_path)
    code = main(["-q", "export", str(continuous_design), "--dt", "0.004", "-o", str(tmp_path / "export")])
    assert code == EXIT_UNSTABLE == 3
    err = capsys.readouterr().err
    assert "destabilizes the sampled-data loop with the nominal plant at dt = 0.004 s: largest closed-loop |z| = 1.0" \
        in err and "ilc design NOMINAL.json --dt 0.004" in err and "--force" in err
    assert _snapshot(tmp_path) == before
    assert main(["-q", "export", str(continuous_design), "--dt", "0.004", "--force", "-o",
                 str(tmp_path / "export")]) == 0
    payload = read_artifact(tmp_path / "export.json").payload
    assert payload["forced"] is True and payload["sampled"]["nominal"]["stable"] is False
    assert payload["sampled"]["nominal"]["max_pole"] > 1


def test_an_invalid_name_changes_no_file(tmp_path, capsys):
    # Issue 12: `--name bad-name` used to replace p.json and p.mat and leave the old p.c/p.h.
    prefix = tmp_path / "p"
    assert main(["-q", "export", str(ilcdata.path("thesis-controller.json")), "--dt", "0.004", "-o", str(prefix)]) == 0
    before = _snapshot(tmp_path)
    assert main(["-q", "export", str(ilcdata.path("thesis-controller.json")), "--dt", "0.002", "--name", "bad-name",
                 "-o", str(prefix)]) == EXIT_ERROR
    assert "'--name': expected a C identifier" in capsys.readouterr().err
    assert _snapshot(tmp_path) == before


@pytest.mark.parametrize("extra, message", [
    (["--format", "json,xml"], "'format': unknown ['xml']"),
    (["--plant", "missing.json"], "--plant 'missing.json': file not found"),
    (["--truth", "missing.json"], "--truth 'missing.json': file not found"),
    (["--w1", "1/(s-1)"], "--w1 has poles"),
])
def test_every_invalid_option_writes_nothing(tmp_path, capsys, extra, message):
    prefix = tmp_path / "p"
    assert main(["-q", "export", str(ilcdata.path("thesis-controller.json")), "--dt", "0.004", *extra,
                 "-o", str(prefix)]) == EXIT_ERROR
    assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_a_continuous_controller_needs_dt(tmp_path, capsys):
    assert main(["-q", "export", str(ilcdata.path("thesis-controller.json")), "-o", str(tmp_path / "p")]) == EXIT_ERROR
    assert "--dt is required for a continuous controller" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_a_designed_filter_is_exported_with_the_controller(tmp_path):
    import control

    C, Gn, F = (ilcdata.load_model(n) for n in ("thesis-controller", "thesis-g2r", "thesis-filter"))
    path = tmp_path / "controller.json"
    write_artifact(path, "controller", {"system": C, "plant": Gn, "w1": ilcdata.load_model("thesis-w1"),
                                        "w2": ilcdata.load_model("thesis-w2"), "filter": F})
    assert main(["-q", "export", str(path), "--dt", "0.004", "--format", "json", "-o", str(tmp_path / "e")]) == 0
    exported = read_export(tmp_path / "e.json")
    w = np.linspace(0.01, 1.0, 200) * np.pi / 0.004
    expected = freqresp(control.c2d(F, 0.004, "tustin") * control.c2d(C, 0.004, "tustin"), w)
    np.testing.assert_allclose(freqresp(exported.system, w), expected, rtol=1e-8)
    assert read_artifact(tmp_path / "e.json").payload["filter_included"] is True
