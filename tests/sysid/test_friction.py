"""Saturation detection and Coulomb friction (the realistic rig's nonlinearities)."""

import math

import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ConfigError
from sysid import CoulombFriction, PDController, VirtualRig, detect_saturation, read_record, square_wave
from sysid.candidates import estimate_friction
from sysid.friction import measurement_resolution, motion


def test_rails_are_extremes_the_record_holds():
    rec = read_record(ilcdata.path("link2-realistic-square.csv"))
    sat = detect_saturation(rec.u)
    assert sat.saturated and (sat.lower, sat.upper) == (-10.0, 10.0) and sat.rails == (-10.0, 10.0)
    assert sat.fraction == pytest.approx(np.mean(np.abs(rec.u) == 10.0))
    free = detect_saturation(read_record(ilcdata.path("link2-square.csv")).u)   # reaches its extremes once
    assert not free.saturated and free.rails is None and free.fraction == 0.0
    one_sided = detect_saturation(np.r_[np.full(50, 5.0), np.linspace(-3, 4, 950)])
    assert one_sided.upper == 5.0 and one_sided.lower is None and one_sided.rails == (-math.inf, 5.0)
    assert "in 5.0 % of the samples" in one_sided.describe()


def test_measurement_resolution_of_an_encoder_and_of_white_noise():
    rng = np.random.default_rng(0)
    smooth = np.cumsum(rng.standard_normal(5000)) * 0.05
    quantum, sigma = measurement_resolution(0.02 * np.round(smooth / 0.02))
    assert quantum == pytest.approx(0.02, rel=1e-9)
    _, sigma = measurement_resolution(np.sin(np.arange(5000) / 200) + 0.02 * rng.standard_normal(5000))
    assert sigma == pytest.approx(0.02, rel=0.1)


def test_drive_is_karnopp_friction():
    c = CoulombFriction(0.3, 1.0)
    u = np.array([2.0, 2.0, 0.2, -0.5, 0.1])
    moving = np.array([True, True, False, False, False])
    direction = np.array([1.0, -1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(c.drive(u, moving, direction), [1.7, 2.3, 0.0, -0.2, 0.0])
    drive, slope = c.input_map(u, moving, direction)(0.3)
    np.testing.assert_allclose(drive, c.drive(u, moving, direction))
    np.testing.assert_allclose(slope, [-1.0, 1.0, 0.0, 1.0, 0.0])
    with pytest.raises(ConfigError, match=r"friction 'level': -0.1; expected a finite number >= 0"):
        CoulombFriction(-0.1, 1.0)


def test_friction_of_another_link_is_estimated():
    # a motor 4/(s (0.2 s + 1)) under PD with 0.5 V of Coulomb friction, encoder 0.01 deg, DAC +-10 V
    plant = control.tf([4.0], [0.2, 1.0, 0.0])
    rig = VirtualRig(plant, PDController(0.8, 0.05, 30.0), quantum=0.01, saturation=10.0, friction=0.5, seed=3)
    rec = rig.run(square_wave(6.0, 0.004, frequency=0.5)[1])
    moving, _, threshold = motion(rec.y, rec.dt)
    assert moving.mean() > 0.5 and threshold == pytest.approx(1.5 * 0.01 / (10 * 0.004))   # 1.5 quanta over 40 ms
    friction, gain, model = estimate_friction(rec, 3)
    assert friction.level == pytest.approx(0.5, rel=0.15) and gain > 0.3
    # on a friction-free record of the same link the level found is negligible
    clean = VirtualRig(plant, PDController(0.8, 0.05, 30.0), quantum=0.01, saturation=10.0, seed=3)
    assert estimate_friction(clean.run(square_wave(6.0, 0.004, frequency=0.5)[1]), 3)[0].level < 0.05
