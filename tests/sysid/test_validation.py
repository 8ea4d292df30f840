"""Set-point-following validation (sec. 4.3)."""

import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ModelError
from sysid.controller import PDController
from sysid.excitation import varying_square_wave
from sysid.rig import VirtualRig
from sysid.validation import SetpointFollowing, setpoint_following

G2 = ilcdata.load_model("thesis-g2")
PD2 = PDController(1.5, 0.1, 30.0)


@pytest.fixture(scope="module")
def setpoint():
    return varying_square_wave(4.0, 0.004, 0.46, seed=3)[1]


def test_true_plant_follows_a_noise_free_record_exactly(setpoint):
    rec = VirtualRig(G2, PD2).run(setpoint)
    result = setpoint_following(G2, PD2, rec)
    assert result.fit == pytest.approx(100.0, abs=1e-7)
    np.testing.assert_allclose(result.yhat, rec.y, atol=1e-9)


def test_noise_limits_the_fit_of_the_true_plant(setpoint):
    clean = VirtualRig(G2, PD2).run(setpoint)
    noisy = VirtualRig(G2, PD2, noise_std=0.02, seed=4).run(setpoint)
    result = setpoint_following(G2, PD2, noisy)
    # the simulation sees no noise, so it reproduces the noise-free run and scores the noise
    np.testing.assert_allclose(result.yhat, clean.y, atol=1e-9)
    expected = 100 * (1 - np.linalg.norm(noisy.y - clean.y) / np.linalg.norm(noisy.y - noisy.y.mean()))
    assert result.fit == pytest.approx(expected, rel=1e-9) and 99 < result.fit < 100
    # the measured record travels with the result, so figs. 4.4/4.5 need nothing else
    np.testing.assert_array_equal(result.y, noisy.y)
    np.testing.assert_array_equal(result.r, noisy.r)
    assert result.dt == noisy.dt
    back = type(result).from_dict(result.to_dict())
    np.testing.assert_array_equal(back.y, result.y)
    np.testing.assert_array_equal(back.yhat, result.yhat)


def test_discrete_plant_and_controller_system(setpoint):
    rec = VirtualRig(G2, PD2).run(setpoint)
    Gd = control.c2d(control.ss(G2), 0.004)
    assert setpoint_following(Gd, PD2.continuous(), rec).fit == pytest.approx(100.0, abs=1e-7)
    with pytest.raises(ModelError, match=r"'G': sample time 0.01 s; expected continuous or the record's dt = 0.004 s"):
        setpoint_following(control.c2d(control.ss(G2), 0.01), PD2, rec)


def test_round_trip(setpoint):
    result = setpoint_following(G2, PD2, VirtualRig(G2, PD2).run(setpoint))
    assert SetpointFollowing.from_dict(result.to_dict()).to_dict() == result.to_dict()
