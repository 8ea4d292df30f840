"""Experiment records: CSV + sidecar and MATLAB files, and the errors for bad input."""

import json

import numpy as np
import pytest
import scipy.io

from ilcbase.errors import DataError
from sysid.record import Record, read_record, sidecar_path, write_record


def _record(n=50, name="exp.csv"):
    rng = np.random.default_rng(3)
    t = np.arange(n) * 0.004
    return Record(t=t, r=np.where(t < 0.1, 15.0, -15.0), u=rng.standard_normal(n), y=rng.standard_normal(n),
                  dt=0.004, metadata={"link": 2, "controller": {"type": "pd", "kp": 1.5, "kd": 0.1, "fc": 30.0}},
                  name=name)


def _write_csv(path, rows, header="t,r,u,y"):
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


def _good_rows(n=20):
    return [f"{k * 0.004:.3f},15,{0.1 * k:.3f},{0.01 * k:.4f}" for k in range(n)]


def test_csv_round_trip_is_exact_with_sidecar(tmp_path):
    rec = _record()
    write_record(tmp_path / "exp.csv", rec)
    back = read_record(tmp_path / "exp.csv")
    for column in "truy":
        np.testing.assert_array_equal(getattr(back, column), getattr(rec, column))
    assert back.dt == 0.004 and back.metadata["link"] == 2
    assert back.metadata["controller"]["kp"] == 1.5
    side = json.loads(sidecar_path(tmp_path / "exp.csv").read_text())
    assert side["units"] == {"t": "s", "r": "deg", "u": "V", "y": "deg"}
    assert "created" not in side and "versions" not in side


def test_write_is_deterministic_and_formats_columns(tmp_path):
    rec = _record()
    a = write_record(tmp_path / "a.csv", rec, formats={"t": ".3f", "y": ".2f"})
    b = write_record(tmp_path / "b.csv", rec, formats={"t": ".3f", "y": ".2f"})
    assert a.read_bytes() == b.read_bytes()
    assert a.read_text().splitlines()[2].startswith("0.004,15.0,")


def test_record_dict_round_trip_and_read_only_arrays():
    rec = _record()
    back = Record.from_dict(rec.to_dict())
    np.testing.assert_array_equal(back.y, rec.y)
    assert back.metadata == rec.metadata and back.name == rec.name
    with pytest.raises(ValueError):
        rec.y[0] = 1.0


def test_mat_file_with_named_variables_and_dt(tmp_path):
    rec = _record()
    path = tmp_path / "exp.mat"
    scipy.io.savemat(path, {"ref": rec.r[:, None], "cmd": rec.u, "pos": rec.y[None, :]})
    back = read_record(path, variables={"r": "ref", "u": "cmd", "y": "pos"}, dt=0.004)
    np.testing.assert_array_equal(back.y, rec.y)
    np.testing.assert_allclose(back.t, rec.t, rtol=0, atol=1e-15)
    with pytest.raises(DataError, match=r"experiment 'exp.mat': no variable 'q' \(column 'y'\); the file has cmd, pos, ref"):
        read_record(path, variables={"r": "ref", "u": "cmd", "y": "q"}, dt=0.004)


def test_mat_columns_of_different_length(tmp_path):
    path = tmp_path / "short.mat"
    scipy.io.savemat(path, {"t": np.arange(10) * 0.1, "r": np.ones(10), "u": np.ones(10), "y": np.ones(9)})
    with pytest.raises(DataError, match=r"experiment 'short.mat': columns differ in length \('t' 10, 'r' 10, 'u' 10, 'y' 9"):
        read_record(path)


def test_missing_file():
    with pytest.raises(DataError, match=r"experiment 'nowhere/x.csv': file not found"):
        read_record("nowhere/x.csv")


def test_missing_column(tmp_path):
    path = _write_csv(tmp_path / "link2.csv", ["0,1,2"], header="t,r,u")
    with pytest.raises(DataError, match=r"experiment 'link2.csv': no column 'y'; the header has t, r, u; "
                                        r"expected columns t, r, u, y"):
        read_record(path)


def test_nan_rows_are_named_as_a_range(tmp_path):
    rows = _good_rows(900)
    for k in range(811, 815):  # data rows 812-815, counted from 1
        rows[k] = rows[k].rsplit(",", 1)[0] + ",nan"
    path = _write_csv(tmp_path / "link2.csv", rows)
    with pytest.raises(DataError, match=r"experiment 'link2.csv': column 'y' has NaN at rows 812-815; "
                                        r"expected finite samples"):
        read_record(path)


def test_inf_sample(tmp_path):
    rows = _good_rows()
    rows[4] = "0.016,15,inf,0.04"
    with pytest.raises(DataError, match=r"column 'u' has inf at row 5; expected finite"):
        read_record(_write_csv(tmp_path / "e.csv", rows))


def test_non_numeric_cell(tmp_path):
    rows = _good_rows()
    rows[2] = "0.008,15,abc,0.02"
    with pytest.raises(DataError, match=r"experiment 'e.csv': column 'u' row 3: 'abc' is not a number"):
        read_record(_write_csv(tmp_path / "e.csv", rows))


def test_non_increasing_time(tmp_path):
    rows = _good_rows()
    rows[6] = rows[5]
    with pytest.raises(DataError, match=r"column 't' is not increasing at row 7 \(t = 0.02 after 0.02\)"):
        read_record(_write_csv(tmp_path / "e.csv", rows))


def test_non_uniform_time(tmp_path):
    rows = [f"{k * 0.004 + (0.004 if k >= 10 else 0):.3f},15,0,0" for k in range(20)]
    with pytest.raises(DataError, match=r"column 't' is not uniform: step 0.008 s at row 11"):
        read_record(_write_csv(tmp_path / "e.csv", rows))


def test_row_with_missing_field_is_a_length_mismatch(tmp_path):
    rows = _good_rows()
    rows[9] = "0.036,15,0.9"
    with pytest.raises(DataError, match=r"experiment 'e.csv': row 10 has 3 fields; expected 4 \(t, r, u, y\)"):
        read_record(_write_csv(tmp_path / "e.csv", rows))


def test_sidecar_with_bad_dt(tmp_path):
    path = _write_csv(tmp_path / "e.csv", _good_rows())
    sidecar_path(path).write_text(json.dumps({"dt": -1}))
    with pytest.raises(DataError, match=r"sidecar 'e.json': field 'dt' is -1; expected a positive sample time"):
        read_record(path)


def test_sidecar_dt_must_match_time_column(tmp_path):
    path = _write_csv(tmp_path / "e.csv", _good_rows())
    sidecar_path(path).write_text(json.dumps({"dt": 0.01}))
    with pytest.raises(DataError, match=r"experiment 'e.csv': dt 0.01 does not match the time column's step 0.004"):
        read_record(path)


def test_unknown_suffix(tmp_path):
    path = tmp_path / "e.txt"
    path.write_text("t,r,u,y\n")
    with pytest.raises(DataError, match=r"unknown suffix '.txt'; expected .csv or .mat"):
        read_record(path)


def test_empty_file_and_single_sample(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(DataError, match=r"experiment 'empty.csv': empty file; expected a header t,r,u,y"):
        read_record(empty)
    with pytest.raises(DataError, match=r"experiment 'one.csv': 1 samples; expected at least 2"):
        read_record(_write_csv(tmp_path / "one.csv", _good_rows(1)))


def test_sidecar_that_is_not_json(tmp_path):
    path = _write_csv(tmp_path / "e.csv", _good_rows())
    sidecar_path(path).write_text("{dt: 0.004")
    with pytest.raises(DataError, match=r"sidecar 'e.json': not valid JSON"):
        read_record(path)


def test_mat_variable_that_is_not_a_vector(tmp_path):
    path = tmp_path / "m.mat"
    scipy.io.savemat(path, {"t": np.arange(4.0), "r": np.ones((4, 2)), "u": np.ones(4), "y": np.ones(4)})
    with pytest.raises(DataError, match=r"variable 'r' \(column 'r'\) is float64 of shape \(4, 2\); expected a real vector"):
        read_record(path)
    with pytest.raises(DataError, match=r"experiment 'm.mat': dt -1.0; expected a positive sample time"):
        scipy.io.savemat(path, {"r": np.ones(4), "u": np.ones(4), "y": np.ones(4)})
        read_record(path, dt=-1.0)


def test_file_that_is_not_a_mat_file(tmp_path):
    path = tmp_path / "fake.mat"
    path.write_text("not a MATLAB file")
    with pytest.raises(DataError, match=r"experiment 'fake.mat': cannot read as MATLAB file"):
        read_record(path)


def test_utf8_byte_order_mark_is_not_part_of_the_header(tmp_path):
    # Excel's "CSV UTF-8" starts the file with a BOM; issue 12: "no column 't'; the header has t, r, u, y"
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + ("t,r,u,y\n" + "\n".join(_good_rows()) + "\n").encode())
    rec = read_record(path)
    assert rec.n == 20 and rec.t[1] == 0.004


def test_csv_that_is_not_utf8(tmp_path):
    path = tmp_path / "latin.csv"
    path.write_bytes(("t,r,u,y\n" + "\n".join(_good_rows()) + "\n# Messung \xfc\n").encode("latin-1"))
    with pytest.raises(DataError, match=r"experiment 'latin.csv': not UTF-8 text \(byte 0xfc at offset \d+\); "
                                        r"expected a file saved as UTF-8"):
        read_record(path)


def test_sidecar_that_is_a_json_list_or_not_utf8(tmp_path):
    path = _write_csv(tmp_path / "exp.csv", _good_rows())
    sidecar_path(path).write_text("[0.004, 1.5]")
    with pytest.raises(DataError, match=r"sidecar 'exp.json': a JSON list; expected an object with fields such as "
                                        r"'dt' and 'controller'"):
        read_record(path)
    sidecar_path(path).write_bytes(b'{"dt": 0.004, "note": "\xe9"}')
    with pytest.raises(DataError, match=r"sidecar 'exp.json': not UTF-8 text"):
        read_record(path)


@pytest.mark.parametrize("column", ["t", "y"])
def test_two_dimensional_columns_are_named(column):
    good = {c: np.arange(5.0) * 0.004 if c == "t" else np.zeros(5) for c in "truy"}
    good[column] = np.zeros((5, 2))
    with pytest.raises(DataError, match=rf"experiment 'two-d': column '{column}' has shape \(5, 2\); expected a 1-D "
                                        r"array of samples"):
        Record(**good, dt=0.004, name="two-d")


def test_dt_that_contradicts_the_file_is_an_error(tmp_path):
    # issue 12: a .mat with 't' and a conflicting --dt silently ignored --dt
    path = tmp_path / "exp.mat"
    t = np.arange(20) * 0.004
    scipy.io.savemat(path, {"t": t, "r": np.ones(20), "u": np.arange(20.0), "y": np.arange(20.0)})
    with pytest.raises(DataError, match=r"experiment 'exp.mat': dt 0.01 s was given but the time variable 't' "
                                        r"says 0.004 s; expected them equal"):
        read_record(path, dt=0.01)
    assert read_record(path, dt=0.004).dt == 0.004   # agreeing values are fine
    csv = _write_csv(tmp_path / "exp.csv", _good_rows())
    sidecar_path(csv).write_text('{"dt": 0.004}')
    with pytest.raises(DataError, match=r"experiment 'exp.csv': dt 0.002 s was given but the sidecar's field 'dt' "
                                        r"says 0.004 s"):
        read_record(csv, dt=0.002)
