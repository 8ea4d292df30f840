"""`ilc identify`: the README's first command, artifacts, controllers in every form, bad input giving exit 2."""

import json
import re
import shutil

import numpy as np
import pytest
import scipy.io

import ilcdata
from ilcbase.artifacts import read_artifact, read_system, write_artifact, encode_system
from ilccli.main import main
from sysid import read_record


def test_bundled_link2_writes_the_plant_artifact(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["identify", "--bundled", "link2", "--orders", "3:6", "--bootstrap", "2"]) == 0
    out = capsys.readouterr().out
    assert "route: discrete (" in out and "selected: order" in out and "AIC" in out
    assert "residuals: auto-correlation" in out and "experiment: slowest pole" in out
    assert "ilc identify: warning: order selection: the chosen order 3 is the lowest of the range 3:6" in out
    path = tmp_path / "out" / "plant-link2.json"
    artifact = read_artifact(path, "plant")
    p = artifact.payload
    assert sorted({row["order"] for row in p["table"]}) == [3, 4, 5, 6]
    assert p["selection"]["order"] == p["order"] and p["selection"]["rule"] == "parsimony"
    assert p["route"] == "discrete" and p["saturation"]["estimation"]["saturated"] is False
    assert {"aic", "fpe", "mdl", "stable", "estimation_fit", "validation_fit"} <= set(p["table"][0])
    assert p["residuals"]["bound"] > 0 and p["advice"]["hold"] > 0
    assert any("lowest of the range" in w for w in p["warnings"])
    G = read_system(path, "plant")
    assert G.dt == 0 and abs(float(G.dcgain()) - 5.4735) / 5.4735 < 0.05  # thesis DC gain of (4.5)
    assert artifact.provenance["inputs"]["estimation"]["path"].endswith("link2-square.csv")
    assert artifact.provenance["config"]["orders"] == "3:6"
    # the uncertainty set on its stated grid, in the .npz: enough for robust.ucover from the artifact alone
    from robust import ucover

    omega, responses = artifact.array("uncertainty_omega"), artifact.array("uncertainty_response")
    assert responses.shape == (omega.size, len(p["uncertainty"]["plants"]))
    assert [k["kind"] for k in p["uncertainty"]["plants"]].count("bootstrap") == 2
    from ilcbase.lti import freqresp

    cover = ucover(responses, freqresp(G, omega)[:, 0, 0], 2, omega=omega)
    assert cover.peak_ratio <= 1.0


def _copy_pair(tmp_path, name="link2"):
    paths = []
    for signal in ("square", "varying"):
        for suffix in (".csv", ".json"):
            shutil.copy(ilcdata.path(f"{name}-{signal}{suffix}"), tmp_path / f"{signal}{suffix}")
        paths.append(tmp_path / f"{signal}.csv")
    return paths


def _quick(est, val, out, *extra):
    return ["identify", str(est), "--validate", str(val), "--orders", "4:5", "--fits", "oe", "--no-decimate",
            "--bootstrap", "0", "-o", str(out), *extra]


def test_records_and_controller_from_the_command_line(tmp_path):
    est, val = _copy_pair(tmp_path)
    out = tmp_path / "plant.json"
    assert main(_quick(est, val, out, "--controller", "1.5,0.1,30")) == 0
    assert read_artifact(out, "plant").payload["controller"]["kp"] == 1.5


def test_controller_as_text_and_as_model_file(tmp_path, capsys):
    est, val = _copy_pair(tmp_path)
    # the PD of (4.2) written as a transfer function: ((kp + kd fc) s + kp fc) / (s + fc)
    text = "(4.5s+45)/(s+30)"
    out_text, out_file, out_pd = (tmp_path / f"{k}.json" for k in ("text", "file", "pd"))
    assert main(_quick(est, val, out_text, "--controller", text)) == 0
    model = tmp_path / "pd.json"
    shutil.copy(ilcdata.path("thesis-pd-link2.json"), model)
    assert main(_quick(est, val, out_file, "--controller", str(model))) == 0
    assert main(_quick(est, val, out_pd)) == 0
    plants = [read_system(p, "plant") for p in (out_text, out_file, out_pd)]
    omega = np.logspace(-1, 2, 30)
    from ilcbase.lti import freqresp

    for G in plants[:2]:   # the same controller in three forms gives the same plant
        np.testing.assert_allclose(freqresp(G, omega), freqresp(plants[2], omega), rtol=1e-6)
    assert read_artifact(out_text, "plant").payload["controller"]["text"] == text


def test_sidecar_controller_as_text(tmp_path):
    est, val = _copy_pair(tmp_path)
    for path in (est, val):
        side = path.with_suffix(".json")
        meta = json.loads(side.read_text())
        meta["controller"] = {"type": "tf", "text": "(4.5s+45)/(s+30)", "discretization": "tustin"}
        side.write_text(json.dumps(meta))
    out = tmp_path / "plant.json"
    assert main(_quick(est, val, out)) == 0
    assert read_artifact(out, "plant").payload["controller"]["type"] == "lti"


def test_mat_records(tmp_path):
    paths = []
    for signal in ("square", "varying"):
        rec = read_record(ilcdata.path(f"link2-{signal}.csv"))
        paths.append(tmp_path / f"{signal}.mat")
        scipy.io.savemat(paths[-1], {"ref": rec.r, "cmd": rec.u, "pos": rec.y})
    out = tmp_path / "plant.json"
    assert main(["identify", str(paths[0]), "--validate", str(paths[1]), "--variables", "r=ref,u=cmd,y=pos",
                 "--dt", "0.004", "--controller", "1.5,0.1,30", "--orders", "4:4", "--fits", "arx", "--no-decimate",
                 "--bootstrap", "0", "-o", str(out)]) == 0
    assert out.is_file()


def test_bom_header_is_read(tmp_path):
    est, val = _copy_pair(tmp_path)
    est.write_bytes(b"\xef\xbb\xbf" + est.read_bytes())
    assert main(_quick(est, val, tmp_path / "plant.json")) == 0


def _break(path, row, column, value):
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    for k in row:
        fields = lines[k].split(",")
        fields[header.index(column)] = value
        lines[k] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("case, message", [
    ("missing", r"experiment '.*nothere.csv': file not found"),
    ("nan", r"experiment 'square.csv': column 'y' has NaN at rows 812-815; expected finite samples"),
    ("column", r"experiment 'square.csv': no column 'y'"),
    ("constant", r"experiment 'square.csv': input 'r' is constant \(15 at every row\)"),
    ("orders", r"'orders': range '9:3' is empty"),
    ("short", r"experiment 'square.csv': 10 samples for 6 parameters; expected more than 12 samples"),
    ("latin1", r"experiment 'square.csv': not UTF-8 text \(byte 0xe9 at offset \d+\)"),
    ("sidecar-list", r"sidecar 'square.json': a JSON list; expected an object"),
    ("controller-text", r"'--controller' '\(s\+1\)/\(s\+', column 10: expected a number, 's' or '\(', found the end"),
    ("controller-gains", r"'--controller': '1.5,0.1'; expected three numbers kp,kd,fc"),
    ("controller-file", r"'--controller': model file 'nothere.json' not found"),
    ("fits", r"'--fits': 'arx,ss'; expected kinds among arx, oe, bj"),
    ("friction", r"'--friction': 'lots'; expected auto, none or a level >= 0 in V"),
    ("dt", r"experiment 'square.csv': dt 0.01 s was given but the sidecar's field 'dt' says 0.004 s"),
    ("sidecar-kp", r"sidecar of 'square.csv', field 'controller': controller 'kp': -1.5; expected a finite number"),
])
def test_bad_input_exits_2_without_artifact(tmp_path, capsys, case, message):
    est, val = _copy_pair(tmp_path)
    args = ["--orders", "3:15"]
    if case == "missing":
        est = tmp_path / "nothere.csv"
    elif case == "nan":
        _break(est, range(812, 816), "y", "nan")
    elif case == "column":
        est.write_text(est.read_text().replace("t,r,u,y", "t,r,u,pos", 1))
    elif case == "constant":
        _break(est, range(1, 2001), "r", "15")
    elif case == "orders":
        args = ["--orders", "9:3"]
    elif case == "short":
        lines = est.read_text().splitlines()
        est.write_text("\n".join(lines[:1] + lines[496:506]) + "\n")  # 10 samples across a set-point edge
    elif case == "latin1":
        est.write_bytes(est.read_bytes() + "# Messung r\xe9elle\n".encode("latin-1"))
    elif case == "sidecar-list":
        est.with_suffix(".json").write_text("[0.004, 1.5, 0.1, 30]")
    elif case == "controller-text":
        args += ["--controller", "(s+1)/(s+"]
    elif case == "controller-gains":
        args += ["--controller", "1.5,0.1"]
    elif case == "controller-file":
        args += ["--controller", "nothere.json"]
    elif case == "fits":
        args += ["--fits", "arx,ss"]
    elif case == "friction":
        args += ["--friction", "lots"]
    elif case == "dt":
        args += ["--dt", "0.01"]
    elif case == "sidecar-kp":
        side = est.with_suffix(".json")
        side.write_text(side.read_text().replace('"kp": 1.5', '"kp": -1.5'))
    out = tmp_path / "plant.json"
    assert main(["identify", str(est), "--validate", str(val), *args, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ilc identify: error: ")
    assert re.search(message, err)
    assert not out.exists() and not list(tmp_path.glob(".plant.json*")) and not list(tmp_path.glob("plant.npz"))


def test_bundled_and_records_together_is_an_error(tmp_path, capsys):
    est, val = _copy_pair(tmp_path)
    assert main(["identify", str(est), "--bundled", "link2"]) == 2
    assert "'--bundled' replaces the record arguments" in capsys.readouterr().err
    assert main(["identify", str(est)]) == 2
    assert "expected an estimation record and '--validate VAL'" in capsys.readouterr().err


def test_bad_variables_option(tmp_path, capsys):
    est, val = _copy_pair(tmp_path)
    assert main(["identify", str(est), "--validate", str(val), "--variables", "q=x"]) == 2
    assert "'--variables': 'q=x'; expected COL=VAR pairs" in capsys.readouterr().err


def test_plant_artifact_reads_back_as_the_identification(tmp_path):
    from sysid import Identification

    out = tmp_path / "plant.json"
    assert main(["identify", "--bundled", "link1", "--orders", "9:10", "--fits", "arx", "--no-decimate",
                 "--bootstrap", "0", "-o", str(out)]) == 0
    payload = read_artifact(out, "plant").payload
    result = Identification.from_dict(payload)
    assert result.to_dict() == payload  # exact through JSON
    assert result.order in (9, 10) and result.plant.dt == 0
