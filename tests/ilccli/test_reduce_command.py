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
