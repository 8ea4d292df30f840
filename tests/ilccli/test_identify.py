"""`ilc identify`: the README's first command, artifacts, and bad input giving exit code 2."""

import re
import shutil

import pytest
import scipy.io

import ilcdata
from ilcbase.artifacts import read_artifact, read_system
from ilccli.main import main
from sysid import read_record


def test_bundled_link2_writes_the_plant_artifact(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["identify", "--bundled", "link2", "--orders", "3:6"]) == 0
    out = capsys.readouterr().out
    assert "order  est. fit %  val. fit %" in out and "selected: order" in out
    artifact = read_artifact(tmp_path / "out" / "plant-link2.json", "plant")
    assert [row["order"] for row in artifact.payload["table"]] == [3, 4, 5, 6]
    assert artifact.payload["selection"]["order"] == artifact.payload["order"]
    G = read_system(tmp_path / "out" / "plant-link2.json", "plant")
    assert G.dt == 0 and abs(float(G.dcgain()) - 5.4735) / 5.4735 < 0.05  # thesis DC gain of (4.5)
    assert artifact.provenance["inputs"]["estimation"]["path"].endswith("link2-square.csv")
    assert artifact.provenance["config"]["orders"] == "3:6"


def _copy_pair(tmp_path, name="link2"):
    paths = []
    for signal in ("square", "varying"):
        for suffix in (".csv", ".json"):
            shutil.copy(ilcdata.path(f"{name}-{signal}{suffix}"), tmp_path / f"{signal}{suffix}")
        paths.append(tmp_path / f"{signal}.csv")
    return paths


def test_records_and_controller_from_the_command_line(tmp_path):
    est, val = _copy_pair(tmp_path)
    out = tmp_path / "plant.json"
    argv = ["identify", str(est), "--validate", str(val), "--orders", "4:5", "--controller", "1.5,0.1,30", "-o", str(out)]
    assert main(argv) == 0
    assert read_artifact(out, "plant").payload["controller"]["kp"] == 1.5


def test_mat_records(tmp_path):
    paths = []
    for signal in ("square", "varying"):
        rec = read_record(ilcdata.path(f"link2-{signal}.csv"))
        paths.append(tmp_path / f"{signal}.mat")
        scipy.io.savemat(paths[-1], {"ref": rec.r, "cmd": rec.u, "pos": rec.y})
    out = tmp_path / "plant.json"
    assert main(["identify", str(paths[0]), "--validate", str(paths[1]), "--variables", "r=ref,u=cmd,y=pos",
                 "--dt", "0.004", "--controller", "1.5,0.1,30", "--orders", "4:4", "-o", str(out)]) == 0
    assert out.is_file()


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
    ("short", r"experiment 'square.csv': 10 samples give 0 regression rows"),
])
def test_bad_input_exits_2_without_artifact(tmp_path, capsys, case, message):
    est, val = _copy_pair(tmp_path)
    orders = "3:15"
    if case == "missing":
        est = tmp_path / "nothere.csv"
    elif case == "nan":
        _break(est, range(812, 816), "y", "nan")
    elif case == "column":
        est.write_text(est.read_text().replace("t,r,u,y", "t,r,u,pos", 1))
    elif case == "constant":
        _break(est, range(1, 2001), "r", "15")
    elif case == "orders":
        orders = "9:3"
    elif case == "short":
        lines = est.read_text().splitlines()
        est.write_text("\n".join(lines[:1] + lines[496:506]) + "\n")  # 10 samples across a set-point edge
    out = tmp_path / "plant.json"
    assert main(["identify", str(est), "--validate", str(val), "--orders", orders, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ilc identify: error: ")
    assert re.search(message, err)
    assert not out.exists() and not list(tmp_path.glob(".plant.json*"))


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
    assert main(["identify", "--bundled", "link1", "--orders", "9:10", "-o", str(out)]) == 0
    payload = read_artifact(out, "plant").payload
    result = Identification.from_dict(payload)
    assert result.to_dict() == payload  # exact through JSON
    assert result.order in (9, 10) and result.plant.dt == 0
