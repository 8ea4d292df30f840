import json

import control
import numpy as np
import pytest

from ilcbase.artifacts import (
    atomic_write,
    decode_array,
    decode_polynomials,
    decode_system,
    encode_array,
    encode_system,
    read_artifact,
    read_system,
    sha256_file,
    system_order,
    write_artifact,
)
from ilcbase.errors import ArtifactError, ModelError


def test_round_trip_payload_arrays_and_provenance(tmp_path):
    rng = np.random.default_rng(0)
    long = rng.standard_normal(10_000)
    source = tmp_path / "input.csv"
    source.write_text("t,r,u,y\n0,0,0,0\n")
    path = write_artifact(
        tmp_path / "plant.json", "plant", {"fit": np.float64(95.25), "orders": (3, 4)},
        arrays={"y": long}, inputs={"estimation": source}, config={"orders": "3:15"},
    )
    art = read_artifact(path, "plant")
    assert art.payload == {"fit": 95.25, "orders": [3, 4]}
    np.testing.assert_array_equal(art.array("y"), long)
    assert art.provenance["inputs"]["estimation"]["sha256"] == sha256_file(source)
    assert art.provenance["config"] == {"orders": "3:15"}
    assert art.provenance["versions"]["control"] == control.__version__
    assert "created" in art.provenance


def test_kind_mismatch_names_file_and_kinds(tmp_path):
    path = write_artifact(tmp_path / "c.json", "controller", {})
    with pytest.raises(ArtifactError, match=r"c\.json.*holds a 'controller'; expected 'plant'"):
        read_artifact(path, "plant")


def test_missing_and_corrupt_files(tmp_path):
    with pytest.raises(ArtifactError, match="nope.json': file not found"):
        read_artifact(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ArtifactError, match=r"not valid JSON .* line 1"):
        read_artifact(bad)
    bad.write_text(json.dumps({"hello": 1}))
    with pytest.raises(ArtifactError, match="not a toolkit artifact"):
        read_artifact(bad)


def test_tampered_array_file_is_detected(tmp_path):
    path = write_artifact(tmp_path / "a.json", "trials", {}, arrays={"e": np.arange(5.0)})
    np.savez_compressed(tmp_path / "a.npz", e=np.arange(6.0))
    with pytest.raises(ArtifactError, match="does not match the recorded sha256"):
        read_artifact(path)


def test_atomic_write_keeps_old_content_when_writer_fails(tmp_path):
    target = tmp_path / "out.json"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_write(target) as handle:
            handle.write("half")
            raise RuntimeError("stage failed")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_atomic_write_gives_umask_permissions_not_private_temp_ones(tmp_path):
    import ilcbase.artifacts as artifacts
    with artifacts.atomic_write(tmp_path / "a.txt") as handle:
        handle.write("x")
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o666 & ~artifacts._UMASK != 0o600


@pytest.mark.parametrize(
    "sys",
    [
        control.tf([8.728e-4, -5.83e-3, 74.27, 2260], [1, 64.89, 574, 412.9]),
        control.tf([[[1.0], [2.0, 1.0]]], [[[1.0, 0.3], [1.0, 2.0, 5.0]]], 0.004),
        control.ss([[0.0, 1.0], [-2.0, -0.1]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.5]]),
        control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[1.0, -3.0]], True),
    ],
)
def test_system_encoding_is_exact(sys):
    back = decode_system(json.loads(json.dumps(encode_system(sys))))
    assert type(back) is type(sys)
    assert back.dt == sys.dt
    if isinstance(sys, control.StateSpace):
        for name in "ABCD":
            np.testing.assert_array_equal(getattr(back, name), getattr(sys, name))
    else:
        for i in range(sys.noutputs):
            for j in range(sys.ninputs):
                np.testing.assert_array_equal(back.num[i][j], sys.num[i][j])
                np.testing.assert_array_equal(back.den[i][j], sys.den[i][j])


@pytest.mark.parametrize("sys", [control.tf([0.0, 0.0, 3.0, 1.0], [0.0, 1.0, 64.89, 574.0, 412.9]),
                                 control.tf([2.0], [1.0, 0.5], 0.004)])
def test_polynomials_read_from_the_record_are_decode_systems(sys):
    record = json.loads(json.dumps(encode_system(sys)))
    record["num"][0][0] = [0.0, *record["num"][0][0]]   # a leading zero, as another writer may store it
    num, den = decode_polynomials(record)
    tf = decode_system(record)
    np.testing.assert_array_equal(num, tf.num[0][0])
    np.testing.assert_array_equal(den, tf.den[0][0])


@pytest.mark.parametrize("sys", [
    control.tf([1.0, 2.0], [1.0, 3.0, 2.0, 7.0]),
    control.tf([[[1.0], [2.0, 1.0]]], [[[1.0, 0.3], [1.0, 2.0, 5.0]]]),
    control.ss([[0.0, 1.0], [-2.0, -0.1]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.5]]),
])
def test_system_order_is_the_number_of_poles(sys):
    assert system_order(json.loads(json.dumps(encode_system(sys)))) == sys.poles().size


def test_polynomials_of_a_record_that_is_not_a_siso_tf_are_refused():
    with pytest.raises(ModelError, match="controller: expected a transfer-function record"):
        decode_polynomials(encode_system(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])), "controller")
    mimo = encode_system(control.tf([[[1.0], [2.0]]], [[[1.0, 0.3], [1.0, 2.0]]]))
    with pytest.raises(ModelError, match="plant: expected a SISO tf record"):
        decode_polynomials(mimo, "plant")
    with pytest.raises(ModelError, match="model: the denominator is zero"):
        decode_polynomials({"form": "tf", "num": [[[1.0]]], "den": [[[0.0, 0.0]]]}, "model")


def test_complex_array_encoding_is_exact():
    a = np.array([[1 + 2j, np.pi - 1e-300j]])
    np.testing.assert_array_equal(decode_array(json.loads(json.dumps(encode_array(a)))), a)


def test_read_system_errors_name_the_field(tmp_path):
    path = write_artifact(tmp_path / "p.json", "plant", {"fit": 1.0})
    with pytest.raises(ArtifactError, match="no system under 'system'"):
        read_system(path)
    path = write_artifact(tmp_path / "q.json", "plant", {"system": {"form": "zpk"}})
    with pytest.raises(ModelError, match="field 'system'.*form 'tf' or 'ss'"):
        read_system(path)


def test_an_edited_payload_is_refused(tmp_path):
    # issue 12: B x 1.05 in a JSON payload was accepted without a word
    path = write_artifact(tmp_path / "p.json", "plant", {"system": encode_system(control.tf([1.0], [1.0, 1.0]))})
    document = json.loads(path.read_text())
    assert set(document["integrity"]) == {"sha256"}
    document["payload"]["system"]["num"][0][0][0] *= 1.05
    path.write_text(json.dumps(document, indent=1))
    with pytest.raises(ArtifactError, match=r"artifact '.*p\.json' was modified after it was written: its content"):
        read_artifact(path)


def test_a_flipped_byte_in_the_npz_is_refused(tmp_path):
    path = write_artifact(tmp_path / "a.json", "trials", {}, arrays={"e": np.arange(1000.0)})
    npz = tmp_path / "a.npz"
    data = bytearray(npz.read_bytes())
    data[len(data) // 2] ^= 0x01
    npz.write_bytes(bytes(data))
    with pytest.raises(ArtifactError, match=r"was modified after it was written: its array file .*a\.npz"):
        read_artifact(path)


def test_documents_without_integrity_field_are_read_as_before(tmp_path):
    # hand-written models and the bundled reference models carry no hash
    path = tmp_path / "m.json"
    path.write_text(json.dumps({"kind": "model", "schema": 1, "payload": {"x": 1}, "arrays": None}))
    assert read_artifact(path).payload == {"x": 1}


@pytest.mark.parametrize("name", ["../x.npz", "/etc/passwd", "sub/x.npz", "..", ""])
def test_an_array_file_outside_the_artifacts_directory_is_refused(tmp_path, name):
    path = tmp_path / "a.json"
    path.write_text(json.dumps({"kind": "trials", "payload": {}, "arrays": {"file": name, "sha256": "0" * 64}}))
    with pytest.raises(ArtifactError, match="is not a file name beside the artifact"):
        read_artifact(path)


def test_non_utf8_artifact_is_named(tmp_path):
    path = tmp_path / "latin.json"
    path.write_bytes('{"kind": "model", "payload": {"name": "Gr\u00fcn"}}'.encode("latin-1"))
    with pytest.raises(ArtifactError, match=r"latin\.json': not UTF-8 text \(byte 0xfc"):
        read_artifact(path)


def test_stale_temporaries_of_dead_writers_are_removed_and_live_ones_kept(tmp_path):
    import os
    import time

    from ilcbase.artifacts import remove_stale_temporaries

    dead = tmp_path / ".plant.json.abcd1234.tmp"       # no process holds its lock
    dead.write_bytes(b"x" * 1000)
    young = tmp_path / ".plant.json.efgh5678.tmp"      # may be between mkstemp and flock
    young.write_bytes(b"y")
    other = tmp_path / ".notes.tmp"                    # not named like ours
    other.write_bytes(b"z")
    old = time.time() - 60
    os.utime(dead, (old, old))
    os.utime(other, (old, old))
    with atomic_write(tmp_path / "live.json") as handle:   # its temporary is locked while written
        live = next(tmp_path.glob(".live.json.*.tmp"))
        os.utime(live, (old, old))
        assert remove_stale_temporaries(tmp_path) == [dead]
        handle.write("{}")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([young.name, other.name, "live.json"])


@pytest.mark.parametrize("output, message", [
    ("", "expected a file name"),
    (".", "is a directory"),
    ("sub", "is a directory"),
    ("file.txt/x.json", "'.*file.txt' is a file, not a directory"),
])
def test_check_output_refuses_unusable_names(tmp_path, monkeypatch, output, message):
    from ilcbase.artifacts import check_output
    from ilcbase.errors import ConfigError

    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    (tmp_path / "file.txt").write_text("")
    with pytest.raises(ConfigError, match=message):
        check_output(output, "-o")
    assert check_output("new/dir/x.json") == tmp_path.joinpath("new/dir/x.json").relative_to(tmp_path)


def test_write_artifact_creates_missing_directories(tmp_path):
    path = write_artifact(tmp_path / "new" / "dir" / "a.json", "trials", {}, arrays={"e": np.ones(3)})
    assert read_artifact(path).array("e").sum() == 3.0


def test_long_arrays_are_stored_short_ones_deflated_and_the_bytes_repeat(tmp_path):
    import zipfile

    rng = np.random.default_rng(1)
    arrays = {"signal": rng.standard_normal(200_000), "norms": np.zeros(1000), "index": np.arange(5)}
    first = write_artifact(tmp_path / "a.json", "trials", {}, arrays=arrays, created=None)
    with zipfile.ZipFile(first.with_suffix(".npz")) as archive:
        kinds = {info.filename: info.compress_type for info in archive.infolist()}
    # 1.6 MB of float64 noise: deflate saves a few percent for seconds of CPU, so it is stored
    assert kinds == {"signal.npy": zipfile.ZIP_STORED, "norms.npy": zipfile.ZIP_DEFLATED,
                     "index.npy": zipfile.ZIP_DEFLATED}
    art = read_artifact(first, "trials")
    for name, value in arrays.items():
        assert np.array_equal(art.array(name), value) and art.array(name).dtype == value.dtype
    second = write_artifact(tmp_path / "b.json", "trials", {}, arrays=arrays, created=None)
    assert first.with_suffix(".npz").read_bytes() == second.with_suffix(".npz").read_bytes()
