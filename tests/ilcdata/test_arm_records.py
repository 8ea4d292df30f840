"""The bundled arm records regenerate byte for byte and are what data/README.md says."""

import numpy as np
import pytest

import ilcdata
from ilc.arm_rig import ARM_PD
from ilcdata.arm_records import AMPLITUDE, EXPERIMENTS, QUANTUM, operating_point, write_all
from sysid import read_mimo_record


def test_arm_records_regenerate_byte_for_byte(tmp_path):
    written = write_all(tmp_path)
    assert [p.stem for p in written] == list(EXPERIMENTS)
    for path in written:
        for suffix in (".csv", ".json"):
            assert path.with_suffix(suffix).read_bytes() == ilcdata.path(path.with_suffix(suffix).name).read_bytes()


def test_arm_records_stay_small():
    total = sum(ilcdata.path(n).stat().st_size for n in ilcdata.names() if n.startswith("arm-"))
    assert total < 400_000


@pytest.mark.parametrize("name", list(EXPERIMENTS))
def test_quantized_within_the_dac_and_about_the_midpoint(name):
    rec = read_mimo_record(ilcdata.path(f"{name}.csv"))
    assert rec.columns == ("t", "r1", "r2", "u1", "u2", "y1", "y2") and rec.dt == 0.004
    np.testing.assert_allclose(rec.y / QUANTUM, np.round(rec.y / QUANTUM), atol=1e-6)
    assert np.max(np.abs(rec.u)) < 10.0  # the amplitudes keep the PD inside the +-10 V DAC: never saturated
    y0, u0 = rec.operating_point()
    np.testing.assert_array_equal(y0, operating_point())
    np.testing.assert_array_equal(u0, [0.0, 0.0])
    excursion = np.abs(rec.r - y0)
    for j, amplitude in enumerate(AMPLITUDE):
        assert set(np.round(np.unique(excursion[:, j]), 9)) <= {0.0, amplitude}


def test_amplitudes_are_the_dac_limit():
    # the digital PD's first response to a swing of 2 A stays within the 10 V DAC, 5 % to spare;
    # 0.1 deg more on joint 1 would not
    kick = [float(pd.discrete(0.004).num[0][0][0] / pd.discrete(0.004).den[0][0][0]) for pd in ARM_PD]
    np.testing.assert_allclose(kick, [5.81, 2.86], atol=0.005)
    assert all(2 * a * k < 9.5 for k, a in zip(kick, AMPLITUDE))
    assert 2 * (AMPLITUDE[0] + 0.1) * kick[0] > 10.0


def test_one_joint_records_show_the_coupling():
    for name, moved, held in (("arm-joint1-square", 0, 1), ("arm-joint2-square", 1, 0)):
        rec = read_mimo_record(ilcdata.path(f"{name}.csv"))
        y0, _ = rec.operating_point()
        np.testing.assert_array_equal(rec.r[:, held], y0[held])
        assert np.max(np.abs(rec.y[:, held] - y0[held])) >= 0.1  # ten counts and more
        assert rec.channel(moved + 1).metadata["controller"] == ARM_PD[moved].to_dict()
