"""Set-point signals of sec. 4.2 and the settling time that sizes the varying square wave."""

import math

import control
import numpy as np
import pytest

from ilcbase.errors import ConfigError, ModelError
from sysid.excitation import settling_time, square_wave, varying_square_wave


def test_square_wave_is_the_thesis_signal():
    t, r = square_wave(8.0, 0.004)  # sec. 4.2: 0.25 Hz, amplitude 15 deg
    assert t.size == 2000 and t[1] == 0.004
    assert set(np.unique(r)) == {-15.0, 15.0}
    np.testing.assert_array_equal(r[:500], 15.0)  # half period 2 s = 500 samples
    np.testing.assert_array_equal(r[500:1000], -15.0)
    np.testing.assert_array_equal(r[1000:1500], 15.0)


def _pulses(r):
    edges = np.flatnonzero(np.diff(r) != 0) + 1
    return np.diff(np.r_[0, edges, r.size])


def test_varying_square_wave_pulses_outlast_the_settling_time():
    settle = 0.46
    t, r = varying_square_wave(20.0, 0.004, settle, widths=(1.5, 4.0), seed=7)
    widths = _pulses(r) * 0.004
    assert set(np.unique(np.abs(r))) == {15.0}
    assert np.all(widths[:-1] >= 1.5 * settle) and np.all(widths <= 4.0 * settle + 0.004)
    assert np.ptp(widths[:-1]) > 0.5 * settle  # the widths really vary
    assert np.all(np.sign(r[np.r_[0, np.cumsum(_pulses(r))[:-1]]])[1:] != np.sign(r[np.r_[0, np.cumsum(_pulses(r))[:-1]]])[:-1])


def test_varying_square_wave_is_seeded_and_scales_with_settling_time():
    _, a = varying_square_wave(20.0, 0.004, 0.5, seed=1)
    _, b = varying_square_wave(20.0, 0.004, 0.5, seed=1)
    _, c = varying_square_wave(40.0, 0.004, 1.0, seed=1)
    np.testing.assert_array_equal(a, b)
    # same draws, twice the settling time -> every pulse twice as long (to one sample)
    assert np.max(np.abs(_pulses(c)[:5] - 2 * _pulses(a)[:5])) <= 1


def test_varying_square_wave_rejects_pulses_shorter_than_settling():
    with pytest.raises(ConfigError, match=r"'widths': \(0.5, 2.0\); expected \(low, high\) with 1 <= low"):
        varying_square_wave(10.0, 0.004, 0.5, widths=(0.5, 2.0))


def test_settling_time_of_a_first_order_lag():
    tau = 0.1  # 2 % settling of 1/(tau s + 1) is tau ln(50)
    assert settling_time(control.tf([1], [tau, 1])) == pytest.approx(tau * math.log(50), abs=2e-4)


def test_settling_time_of_the_link2_loop_matches_the_lead_measurement():
    import ilcdata

    G, C = ilcdata.load_model("thesis-g2"), ilcdata.load_model("thesis-pd-link2")
    T = control.feedback(control.c2d(control.ss(G), 0.004) * control.ss(control.c2d(C, 0.004, "tustin")), 1)
    # brief: about 0.47 s for link 2 (linear closed loop, 2 %), at 4 ms resolution
    assert settling_time(T) == pytest.approx(0.464, abs=0.008)


def test_settling_time_rejects_unstable_systems():
    with pytest.raises(ModelError, match=r"'sys': unstable, so its step response never settles"):
        settling_time(control.tf([1], [1, -1]))


def test_bad_signal_parameters():
    with pytest.raises(ConfigError, match=r"'dt': -1; expected a positive finite number"):
        square_wave(1.0, -1)
    with pytest.raises(ConfigError, match=r"'duration' 0.004 s at dt 0.004 s gives 1 samples"):
        square_wave(0.004, 0.004)


def test_settling_tolerance_is_checked():
    with pytest.raises(ConfigError, match=r"'tolerance': 2; expected a fraction in \(0, 1\)"):
        settling_time(control.tf([1], [1, 1]), tolerance=2)
