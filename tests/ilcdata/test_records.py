"""The bundled virtual-rig records regenerate byte for byte and are what data/README.md says."""

import numpy as np

import ilcdata
from ilcdata.records import NOISE_STD, record, write_all
from sysid import read_record


def test_records_regenerate_byte_for_byte(tmp_path):
    written = write_all(tmp_path)
    assert len(written) == 8
    for path in written:
        for suffix in (".csv", ".json"):
            assert path.with_suffix(suffix).read_bytes() == ilcdata.path(path.with_suffix(suffix).name).read_bytes()


def test_bundled_data_stay_small():
    total = sum(ilcdata.path(n).stat().st_size for n in ilcdata.names() if n.startswith("link"))
    assert total < 450_000  # "a few hundred kB in total at most"


def test_noise_only_record_is_truth_plus_noise():
    rec = read_record(ilcdata.path("link2-square.csv"))
    clean = record(2, "", "square")  # generated without rounding; the noise is seeded
    assert rec.metadata["source"]["rig"]["noise_std"] == NOISE_STD and rec.dt == 0.004
    np.testing.assert_allclose(rec.y, clean.y, atol=5e-5)  # the file keeps 4 decimals
    assert set(np.unique(np.abs(rec.r))) == {15.0}


def test_realistic_record_is_quantized_and_saturated():
    rec = read_record(ilcdata.path("link1-realistic-varying.csv"))
    np.testing.assert_allclose(rec.y / 0.02, np.round(rec.y / 0.02), atol=1e-9)
    assert np.max(np.abs(rec.u)) == 10.0
    assert rec.metadata["source"]["excitation"]["settling_time_s"] > 1.0  # saturation slows the swing
