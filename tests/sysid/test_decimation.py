"""Decimation for slow loops: bandwidth, factor, anti-alias filter, back to the record's rate."""

import control
import numpy as np
import pytest

from ilcbase.errors import ConfigError
from ilcbase.lti import freqresp
from sysid import decimate, decimation_factor, loop_bandwidth, oe
from sysid.decimation import MIN_SAMPLES, to_sample_time


def test_bandwidth_and_factor():
    T = control.c2d(control.tf([1.0], [1.0, 1.0]), 0.004)       # first-order loop, 1 rad/s
    assert loop_bandwidth(T) == pytest.approx(1.0, rel=0.02)
    assert decimation_factor(1.0, 0.004, 100000) == 37            # floor(0.15 / 0.004)
    assert decimation_factor(1.0, 0.004, 2000) == 2000 // MIN_SAMPLES   # keeps 200 samples
    assert decimation_factor(100.0, 0.004, 100000) == 1           # a fast loop is not decimated
    with pytest.raises(ConfigError, match=r"'bandwidth': 0; expected a positive frequency"):
        decimation_factor(0, 0.004, 1000)
    with pytest.raises(ConfigError, match=r"'factor': 0; expected an integer >= 1"):
        decimate(np.ones(10), 0)


def test_a_slow_loop_fitted_on_decimated_data_comes_back_at_the_record_rate():
    # T(s) = 1 / ((s/0.5 + 1)(s/3 + 1)) sampled at 4 ms: dominant pole |z| = 0.998
    T = control.c2d(control.tf([1.0], np.polymul([2.0, 1.0], [1 / 3, 1.0])), 0.004)
    rng = np.random.default_rng(2)
    r = np.repeat(rng.choice([-15.0, 15.0], 40), 500)             # 80 s of set-point levels
    y = np.asarray(control.forced_response(T, U=r).outputs).ravel() + 0.02 * rng.standard_normal(r.size)
    factor = decimation_factor(loop_bandwidth(T), 0.004, r.size)
    assert factor >= 20
    model = oe(decimate(y, factor), decimate(r, factor), 3, 2, 0, dt=0.004 * factor)   # nk = 0 at the coarse rate
    back = to_sample_time(model.model, 0.004)
    assert back.dt == 0.004 and float(back.D[0, 0]) == 0.0        # strictly proper, as T is
    omega = np.logspace(-2, np.log10(3.0), 60)   # up to the band's end, below the new Nyquist frequency
    ratio = freqresp(back, omega)[:, 0, 0] / freqresp(T, omega)[:, 0, 0]
    # band-limited equivalence with the hold delay restored; the coarse model (h = 0.3 s) is good to
    # a few tenths of a dB and a degree where |T| > 0.2 (without the restored hold delay the phase
    # would be off by w (h - dt)/2 = 25 degrees at 3 rad/s)
    assert np.max(np.abs(20 * np.log10(np.abs(ratio)))) < 0.5
    assert np.max(np.abs(np.angle(ratio, deg=True))) < 2.0
