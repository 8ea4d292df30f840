import control
import numpy as np
import pytest

import ilcdata
from ilcbase.artifacts import read_artifact, write_artifact
from ilccli.main import main
from robust import robust_performance

PLANT = str(ilcdata.path("thesis-g2r.json"))
CONTROLLER = str(ilcdata.path("thesis-controller.json"))
WEIGHTS = ["--w1", "thesis", "--w2", "tau=0.01,r0=0.5,rinf=2"]


def test_thesis_controller_with_filter(tmp_path, capsys):
    out = tmp_path / "analysis.json"
    code = main(["-q", "analyze", "--plant", PLANT, "--controller", CONTROLLER, *WEIGHTS, "--filter", "10",
                 "-o", str(out)])
    assert code == 0
    artifact = read_artifact(out, "analysis")
    # thesis sec. 5.6: 1.0781 (+-0.001), violated between about 14 and 22 rad/s
    assert artifact.payload["peak"] == pytest.approx(1.0781, abs=1e-3)
    assert artifact.payload["mu_peak"] == pytest.approx(1.0781, abs=1e-3)
    assert not artifact.payload["holds"]
    (low, high), = artifact.payload["violations"]
    assert 13.5 < low < 14.5 and 21.5 < high < 22.5
    api = robust_performance(ilcdata.load_model("thesis-controller"), ilcdata.load_model("thesis-g2r"),
                             ilcdata.load_model("thesis-w1"), ilcdata.load_model("thesis-w2"),
                             artifact.array("omega"), filter=ilcdata.load_model("thesis-filter"))
    np.testing.assert_allclose(artifact.array("direct"), api.direct, rtol=1e-12)
    np.testing.assert_allclose(artifact.array("mu_upper"), api.mu.upper, rtol=1e-9)
    assert "is violated" in capsys.readouterr().out


def test_weights_from_a_controller_artifact(tmp_path):
    controller = tmp_path / "controller.json"
    write_artifact(controller, "controller", {"system": ilcdata.load_model("thesis-controller"),
                                              "w1": ilcdata.load_model("thesis-w1"),
                                              "w2": ilcdata.load_model("thesis-w2")})
    out = tmp_path / "analysis.json"
    assert main(["-q", "analyze", "--plant", PLANT, "--controller", str(controller), "--omega", "1e-2:1e3:400",
                 "-o", str(out)]) == 0
    payload = read_artifact(out).payload
    assert payload["peak"] == pytest.approx(0.6312, abs=5e-4) and payload["holds"]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--w1", "thesis"], "--w2 is needed"),
        ([*WEIGHTS, "--filter", "-3"], "cut-off frequency must be positive"),
        ([*WEIGHTS, "--omega", "1:0.1:10"], "expected 0 < LOW < HIGH"),
        ([*WEIGHTS, "--omega", "1e-3:1e3"], "expected LOW:HIGH:N"),
        (["--w1", "(s+1", "--w2", "tau=0.01,r0=0.5,rinf=2"], "--w1 '(s+1', column 5"),
        (["--w1", "thesis", "--w2", "tau=0.01,r0=0.5"], "missing rinf"),
    ],
)
def test_bad_input_exits_2_without_artifact(tmp_path, capsys, extra, message):
    out = tmp_path / "analysis.json"
    assert main(["analyze", "--plant", PLANT, "--controller", CONTROLLER, *extra, "-o", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_destabilizing_controller_exits_2(tmp_path, capsys):
    bad = tmp_path / "c.json"
    write_artifact(bad, "model", {"system": control.tf([-5.0], [1.0])})
    out = tmp_path / "analysis.json"
    assert main(["analyze", "--plant", PLANT, "--controller", str(bad), *WEIGHTS, "-o", str(out)]) == 2
    assert "does not stabilize the plant" in capsys.readouterr().err
    assert not out.exists()


def test_a_discrete_controller_is_analysed_in_its_digital_loop(tmp_path):
    """A controller designed for the digital loop (here the thesis's, by Tustin at 4 ms) is judged on the
    unit circle with the ZOH plant and Tustin weights: the peak equals robust.sampled_loop's."""
    from robust import sampled_loop, tustin

    dt = 0.004
    discrete = tmp_path / "discrete.json"
    write_artifact(discrete, "controller", {"system": tustin(ilcdata.load_model("thesis-controller"), dt),
                                            "w1": ilcdata.load_model("thesis-w1"),
                                            "w2": ilcdata.load_model("thesis-w2")})
    out = tmp_path / "analysis.json"
    assert main(["-q", "analyze", "--plant", PLANT, "--controller", str(discrete), "-o", str(out)]) == 0
    artifact = read_artifact(out, "analysis")
    assert artifact.payload["dt"] == dt and artifact.array("omega")[-1] == pytest.approx(np.pi / dt, rel=1e-15)
    loop = sampled_loop(ilcdata.load_model("thesis-controller"), ilcdata.load_model("thesis-g2r"), dt,
                        ilcdata.load_model("thesis-w1"), ilcdata.load_model("thesis-w2"))
    # both refine the peak between grid points of different grids: 1e-6 relative
    assert artifact.payload["peak"] == pytest.approx(loop.rp_peak, rel=1e-6)
