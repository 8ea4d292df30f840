"""Multi-channel records: the t,r1..,u1..,y1.. CSV format, its sidecar, and errors naming file, column and rows."""

import json

import numpy as np
import pytest

from ilcbase.errors import DataError
from sysid.mimo_record import MimoRecord, mimo_columns, read_mimo_record, write_mimo_record
from sysid.record import Record, sidecar_path


def _record(n=50, outputs=2, inputs=2, seed=0, **meta):
    rng = np.random.default_rng(seed)
    metadata = {"controller": [{"type": "pd", "kp": 1.0, "kd": 0.25, "fc": 20.0},
                               {"type": "pd", "kp": 0.6, "kd": 0.08, "fc": 30.0}][:outputs],
                "operating_point": {"y": [47.16, -113.58][:outputs], "u": [0.0] * inputs}, **meta}
    return MimoRecord(t=np.arange(n) * 0.004, r=rng.standard_normal((n, outputs)), u=rng.standard_normal((n, inputs)),
                      y=rng.standard_normal((n, outputs)), dt=0.004, metadata=metadata, name="arm.csv")


def _write_csv(path, header, rows):
    path.write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
    return path


def test_columns_are_one_r_u_y_per_channel():
    assert mimo_columns(2) == ("t", "r1", "r2", "u1", "u2", "y1", "y2")
    assert mimo_columns(2, 3) == ("t", "r1", "r2", "u1", "u2", "u3", "y1", "y2")


def test_csv_round_trip_is_exact_with_sidecar(tmp_path):
    rec = _record()
    path = write_mimo_record(tmp_path / "arm.csv", rec)
    assert path.read_text().splitlines()[0] == "t,r1,r2,u1,u2,y1,y2"
    back = read_mimo_record(path)
    for kind in ("t", "r", "u", "y"):
        np.testing.assert_array_equal(getattr(back, kind), getattr(rec, kind))
    side = json.loads(sidecar_path(path).read_text())
    assert side["columns"] == ["t", "r1", "r2", "u1", "u2", "y1", "y2"] and side["dt"] == 0.004
    assert back.metadata["controller"][1]["kp"] == 0.6
    y0, u0 = back.operating_point()
    np.testing.assert_array_equal(y0, [47.16, -113.58])
    np.testing.assert_array_equal(u0, [0.0, 0.0])


def test_write_is_deterministic_with_formats_per_kind_and_column(tmp_path):
    rec = _record()
    a = write_mimo_record(tmp_path / "a.csv", rec, formats={"t": ".3f", "y": ".2f", "y2": ".4f"})
    b = write_mimo_record(tmp_path / "b.csv", rec, formats={"t": ".3f", "y": ".2f", "y2": ".4f"})
    assert a.read_bytes() == b.read_bytes()
    first = a.read_text().splitlines()[1].split(",")
    assert first[0] == "0.000" and len(first[5].split(".")[1]) == 2 and len(first[6].split(".")[1]) == 4


def test_dict_round_trip_and_read_only_arrays():
    rec = _record()
    back = MimoRecord.from_dict(json.loads(json.dumps(rec.to_dict())))
    np.testing.assert_array_equal(back.u, rec.u)
    assert back.metadata == rec.metadata and (back.outputs, back.inputs, back.n) == (2, 2, 50)
    with pytest.raises(ValueError):
        rec.y[0, 0] = 1.0


def test_siso_csv_reads_as_one_channel(tmp_path):
    path = _write_csv(tmp_path / "link.csv", "t,r,u,y", [f"{k * 0.004:.3f},15,{k},{0.1 * k}" for k in range(10)])
    rec = read_mimo_record(path)
    assert (rec.outputs, rec.inputs) == (1, 1)
    np.testing.assert_array_equal(rec.u[:, 0], np.arange(10.0))


def test_channel_is_a_siso_record_with_its_own_controller():
    rec = _record()
    one = rec.channel(2)
    assert isinstance(one, Record) and one.name == "arm.csv[2]"
    np.testing.assert_array_equal(one.y, rec.y[:, 1])
    assert one.metadata["controller"]["kp"] == 0.6 and one.metadata["channel"] == 2
    with pytest.raises(DataError, match=r"experiment 'arm.csv': channel 3; expected 1..2"):
        rec.channel(3)


def test_missing_channel_column(tmp_path):
    path = _write_csv(tmp_path / "arm.csv", "t,r1,r2,u1,u3,y1", ["0,1,2,3,4,5"])
    with pytest.raises(DataError, match=r"experiment 'arm.csv': no column 'u2', 'y2'; the header has t, r1, r2, u1, "
                                        r"u3, y1; expected columns t, r1..rp, u1..um, y1..yp"):
        read_mimo_record(path)


def test_missing_time_column(tmp_path):
    path = _write_csv(tmp_path / "arm.csv", "r1,u1,y1", ["1,2,3"])
    with pytest.raises(DataError, match=r"experiment 'arm.csv': no column 't'"):
        read_mimo_record(path)


def test_nan_rows_of_one_channel_are_named(tmp_path):
    rows = [f"{k * 0.004:.3f},1,2,0,0,0.1,{'nan' if 4 <= k <= 6 else 0.2}" for k in range(20)]
    path = _write_csv(tmp_path / "arm.csv", "t,r1,r2,u1,u2,y1,y2", rows)
    with pytest.raises(DataError, match=r"experiment 'arm.csv': column 'y2' has NaN at rows 5-7; expected finite"):
        read_mimo_record(path)


def test_non_numeric_cell_and_short_row(tmp_path):
    rows = [f"{k * 0.004:.3f},1,2,0,0,0.1,0.2" for k in range(10)]
    rows[3] = "0.012,1,2,abc,0,0.1,0.2"
    with pytest.raises(DataError, match=r"experiment 'arm.csv': column 'u1' row 4: 'abc' is not a number"):
        read_mimo_record(_write_csv(tmp_path / "arm.csv", "t,r1,r2,u1,u2,y1,y2", rows))
    rows[3] = "0.012,1,2,0,0"
    with pytest.raises(DataError, match=r"row 4 has 5 fields; expected 7"):
        read_mimo_record(_write_csv(tmp_path / "arm.csv", "t,r1,r2,u1,u2,y1,y2", rows))


def test_non_uniform_time(tmp_path):
    rows = [f"{k * 0.004 + (0.004 if k >= 10 else 0):.3f},1,2,0,0,0.1,0.2" for k in range(20)]
    with pytest.raises(DataError, match=r"column 't' is not uniform: step 0.008 s at row 11"):
        read_mimo_record(_write_csv(tmp_path / "arm.csv", "t,r1,r2,u1,u2,y1,y2", rows))


def test_missing_file_and_wrong_suffix(tmp_path):
    with pytest.raises(DataError, match=r"file not found"):
        read_mimo_record(tmp_path / "none.csv")
    (tmp_path / "arm.mat").write_bytes(b"")
    with pytest.raises(DataError, match=r"unknown suffix '.mat'; expected .csv"):
        read_mimo_record(tmp_path / "arm.mat")


def test_setpoints_and_outputs_must_pair_up():
    with pytest.raises(DataError, match=r"experiment 'x': 2 set-point columns but 1 output columns"):
        MimoRecord(np.arange(5.0), np.zeros((5, 2)), np.zeros((5, 2)), np.zeros((5, 1)), 1.0, name="x")


def test_bad_operating_point_is_named():
    rec = _record(operating_point={"y": [1.0], "u": [0.0, 0.0]})
    with pytest.raises(DataError, match=r"sidecar field 'operating_point.y' is \[1.0\]; expected 2 finite values"):
        rec.operating_point()


def test_dt_must_match_the_time_column():
    with pytest.raises(DataError, match=r"dt 0.002 does not match the time column's step 0.004"):
        MimoRecord(np.arange(5) * 0.004, np.zeros((5, 1)), np.zeros((5, 1)), np.zeros((5, 1)), 0.002)


def test_empty_file_and_bad_shapes(tmp_path):
    (tmp_path / "arm.csv").write_text("")
    with pytest.raises(DataError, match=r"experiment 'arm.csv': empty file"):
        read_mimo_record(tmp_path / "arm.csv")
    with pytest.raises(DataError, match=r"experiment 'x': 'u' has shape \(5, 2, 1\); expected \(samples, channels\)"):
        MimoRecord(np.arange(5.0), np.zeros((5, 1)), np.zeros((5, 2, 1)), np.zeros((5, 1)), 1.0, name="x")
