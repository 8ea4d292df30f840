import control
import numpy as np
import pytest

import ilcdata
from ilcbase.artifacts import read_artifact, read_system, write_artifact
from ilcbase.lti import freqresp
from ilccli.main import main
from robust import balanced_reduction


def test_bundled_plant_to_nominal_artifact(tmp_path, capsys):
    out = tmp_path / "nominal.json"
    assert main(["-q", "reduce", "--bundled", "thesis-g2", "--order", "3", "-o", str(out)]) == 0
    artifact = read_artifact(out, "nominal")
    Gn = read_system(out, "nominal")
    api = balanced_reduction(ilcdata.load_model("thesis-g2"), 3)
    w = np.logspace(-2, 3, 50)
    np.testing.assert_allclose(freqresp(Gn, w), freqresp(api.system, w), rtol=1e-12)
    # the transfer-function form and the Bode data of figs. 4.8-4.9 are in the artifact
    tf = read_system(out, "nominal", key="tf")
    np.testing.assert_allclose(freqresp(tf, w), freqresp(Gn, w), rtol=1e-8)
    omega, full, reduced = artifact.array("omega"), artifact.array("full"), artifact.array("reduced")
    np.testing.assert_allclose(full, freqresp(ilcdata.load_model("thesis-g2"), omega), rtol=1e-12)
    np.testing.assert_allclose(reduced, freqresp(Gn, omega), rtol=1e-10)
    assert artifact.payload["method"] == "spa" and artifact.payload["order"] == 3
    assert artifact.provenance["inputs"]["plant"]["sha256"]
    printed = capsys.readouterr().out
    assert "Hankel singular values: 2.892" in printed and "relative difference" in printed


def test_matchdc_is_matlabs_name_of_spa(tmp_path):
    spa, matchdc = tmp_path / "spa.json", tmp_path / "matchdc.json"
    for out, method in ((spa, "spa"), (matchdc, "matchdc")):
        assert main(["-q", "reduce", "--bundled", "thesis-g2", "--method", method, "-o", str(out)]) == 0
    assert read_artifact(matchdc).payload["method"] == "spa"   # the artifact names the method by one name
    a, b = read_system(spa), read_system(matchdc)
    np.testing.assert_array_equal(a.A, b.A)
    np.testing.assert_array_equal(a.D, b.D)


def test_plant_artifact_and_truncation(tmp_path):
    plant = tmp_path / "plant.json"
    write_artifact(plant, "plant", {"system": control.ss(ilcdata.load_model("thesis-g1"))})
    out = tmp_path / "nominal.json"
    assert main(["-q", "reduce", str(plant), "--order", "4", "--method", "truncate", "-o", str(out)]) == 0
    payload = read_artifact(out).payload
    assert payload["method"] == "truncate" and read_system(out).nstates == 4
    assert payload["error"] <= payload["bound"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--bundled", "thesis-g2", "--order", "9"], "'order' must be an integer from 0 to 5"),
        (["missing.json"], "file not found"),
        (["--bundled", "thesis-g2", "PLANT.json"], "either PLANT.json or --bundled"),
        ([], "expected PLANT.json"),
    ],
)
def test_bad_input_exits_2_without_artifact(tmp_path, capsys, args, message):
    out = tmp_path / "nominal.json"
    assert main(["reduce", *args, "-o", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_integrator_plant_is_refused_with_a_suggestion(tmp_path, capsys):
    plant = tmp_path / "plant.json"
    write_artifact(plant, "plant", {"system": control.tf([1.0], [1.0, 2.0, 0.0])})
    assert main(["reduce", str(plant), "--order", "1", "-o", str(tmp_path / "n.json")]) == 2
    assert "on the imaginary axis" in capsys.readouterr().err


def _two_by_two_with_integrators():
    """G(s) = [[2/s + 3/(s+1), 1/(s+4)], [0.5/(s+2), 1/s + 4/((s+3)(s+10))]]: one integrator per output."""
    G = control.tf([[[2.0], [1.0]], [[0.5], [1.0]]], [[[1.0, 0.0], [1.0, 4.0]], [[1.0, 2.0], [1.0, 0.0]]])
    G = G + control.tf([[[3.0], [0.0]], [[0.0], [4.0]]], [[[1.0, 1.0], [1.0]], [[1.0], [1.0, 13.0, 30.0]]])
    return control.ss(G)


def test_mimo_plant_with_integrators_reduces_with_keep_integrators(tmp_path, capsys):
    G = _two_by_two_with_integrators()
    plant, out = tmp_path / "plant.json", tmp_path / "nominal.json"
    write_artifact(plant, "plant", {"system": G})
    assert main(["reduce", str(plant), "--order", "4", "-o", str(out)]) == 2     # refused by default
    assert "--keep-integrators" in capsys.readouterr().err and not out.exists()
    assert main(["-q", "reduce", str(plant), "--order", "4", "--keep-integrators", "-o", str(out)]) == 0
    payload = read_artifact(out, "nominal").payload
    Gn = read_system(out, "nominal")
    assert (payload["n_boundary"], Gn.nstates, Gn.ninputs, Gn.noutputs) == (2, 4, 2, 2)
    assert payload["error"] <= payload["bound"]
    np.testing.assert_allclose(np.sort(np.abs(Gn.poles()))[:2], 0.0, atol=1e-12 * np.abs(G.poles()).max())
    w = np.logspace(-4, 3, 200)    # G - Gr within the bound, down to where G is the integrators' 1/s
    assert np.linalg.norm(freqresp(G, w) - freqresp(Gn, w), 2, axis=(1, 2)).max() <= payload["bound"] * (1 + 1e-6)
    assert "poles on or within 1e-06 x max|p|" in capsys.readouterr().out


def test_identified_arm_plant_reduces_with_its_integrators_kept(tmp_path, capsys):
    # Issue 14: the arm's 2x2 output-error plant (one integrator per joint, 8 states) has its
    # integrators at -6e-8 and -6e-7 rad/s after d2c; the default mode must say so.
    plant, out = tmp_path / "plant.json", tmp_path / "nominal.json"
    assert main(["-q", "identify", str(ilcdata.path("arm-square.csv")), "--validate", str(ilcdata.path("arm-varying.csv")),
                 "--orders", "3:3", "--route", "auto", "--integrators", "diagonal", "-o", str(plant)]) == 0
    capsys.readouterr()
    assert main(["reduce", str(plant), "-o", str(out)]) == 2 and not out.exists()
    err = capsys.readouterr().err
    assert "within 1e-06 x max|p|" in err and "--keep-integrators" in err
    assert main(["-q", "reduce", str(plant), "--order", "4", "--keep-integrators", "-o", str(out)]) == 0
    payload = read_artifact(out, "nominal").payload
    assert payload["n_boundary"] == 2 and payload["error"] <= payload["bound"]
    G, Gn = read_system(plant, "plant"), read_system(out, "nominal")
    # Above 0.1 rad/s: below it the plant's own response is not determined to the bound's level (rounding
    # its A by eps moves G by 30 at 0.01 rad/s, 0.14 at 0.1; eigenvector condition ~1e8). Order 4: bound 7.3.
    w = np.logspace(-1, 3, 200)
    assert np.linalg.norm(freqresp(G, w) - freqresp(Gn, w), 2, axis=(1, 2)).max() <= payload["bound"] * (1 + 1e-6)
