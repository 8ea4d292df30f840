import numpy as np
import pytest

import ilcdata
from ilcbase.artifacts import write_artifact
from ilcbase.lti import freqresp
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
