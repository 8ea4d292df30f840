import numpy as np
import pytest

from ilc.motor import MotorParameters, motor_constants, motor_plant
from ilcbase.errors import ConfigError


def test_default_motor_matches_the_thesis_rig():
    motor = MotorParameters()
    assert motor.gear_ratio == pytest.approx(5.9 * 86 / 30)  # thesis sec. 3.1
    # thesis sec. 3.1: no-load speed 6151 rpm; the data sheet values give 6243 rpm (+1.5 %)
    assert motor.no_load_speed == pytest.approx(6151, rel=0.02)


def test_motor_constants_follow_2_9():
    motor = MotorParameters()
    I, b = 0.2, 0.01
    K1, K2 = motor_constants(motor, I, b)
    eta, R, Km = motor.gear_ratio, motor.resistance, motor.torque_constant
    assert K1 == pytest.approx(R / Km * (motor.rotor_inertia + I / eta**2) * eta, rel=1e-14)
    assert K2 == pytest.approx((motor.back_emf_constant + R / Km * (motor.viscous_friction + b / eta**2)) * eta, rel=1e-14)
    # the same constants seen from the load: K1 = (I + eta^2 I_m) / (eta Km / R), etc.
    k = eta * Km / R
    assert K1 == pytest.approx((I + motor.reflected_inertia) / k, rel=1e-12)
    assert K2 == pytest.approx((b + motor.damping) / k, rel=1e-12)


def test_motor_plant_is_an_integrator_with_a_mechanical_pole():
    motor = MotorParameters()
    plant = motor_plant(motor, 0.2)
    K1, K2 = motor_constants(motor, 0.2)
    p = np.sort(plant.poles().real)
    np.testing.assert_allclose(p, [-K2 / K1, 0.0], atol=1e-12)
    # velocity gain: deg/s per command volt = gain * 180/pi / K2
    s = 1e-6j
    assert abs(complex(plant(s)) * s) == pytest.approx(motor.amplifier_gain * 180 / np.pi / K2, rel=1e-5)


def test_bad_motor():
    with pytest.raises(ConfigError, match="motor parameter 'resistance' = 0.0"):
        MotorParameters(resistance=0.0)
    with pytest.raises(ConfigError, match="load inertia"):
        motor_constants(MotorParameters(), -1.0)
