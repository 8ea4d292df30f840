import math

import control
import numpy as np
import pytest
import scipy.integrate

from ilc.actuated_arm import ActuatedArm
from ilc.dynamics import ArmParameters, inertia_matrix
from ilc.motor import motor_plant
from ilcbase.errors import ConfigError


def test_single_joint_reduces_to_the_motor_model_2_9():
    # Joint 2 with joint 1 locked (link 1 given an enormous inertia, so it does not move):
    # the load is m22 = m2 lc2^2 + I2 and the step response is (2.9) with the stage's gain.
    base = ArmParameters.default()
    locked = ArmParameters(base.a1, base.a2, base.m1, base.m2, base.lc1, base.lc2, 1e12, base.I2)
    model = ActuatedArm(arm=locked)
    load = inertia_matrix(np.zeros(2), locked)[1, 1]
    plant = motor_plant(model.motors[1], load, degrees=False)
    t = np.arange(0, 2.0, 0.004)
    expected = control.step_response(plant, t).outputs.reshape(-1)
    step = model.stepper(0.004, 4)
    state, angle = (0.0, 0.0, 0.0, 0.0), []
    for _ in t:
        angle.append(state[1])
        state = step(*state, 0.0, 1.0)
    # RK4 at 1 ms on a 4 ms hold: error ~ (h / tau)^4 with tau = K1/K2 ~ 0.5 s
    np.testing.assert_allclose(angle, expected, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_rk4_kernel_matches_the_numpy_model_through_solve_ivp(gravity):
    model = ActuatedArm(arm=ArmParameters.from_bars(gravity=gravity))
    step = model.stepper(0.004, 4)
    state = (-0.3, -1.2, 0.4, -0.2)
    volts = (1.5, -0.7)
    ours = state
    for _ in range(250):  # 1 s
        ours = step(*ours, *volts)
    ref = scipy.integrate.solve_ivp(model.derivative, (0, 1.0), state, args=(np.array(volts),),
                                    rtol=1e-11, atol=1e-12, method="DOP853")
    np.testing.assert_allclose(ours, ref.y[:, -1], rtol=1e-8, atol=1e-10)


def test_actuator_constants():
    model = ActuatedArm()
    motor = model.motors[0]
    assert model.gains[0] == pytest.approx(motor.gear_ratio * motor.torque_constant * 2.4 / motor.resistance)
    assert math.isclose(model.damping[1], motor.damping)
    with pytest.raises(ConfigError, match="'joint_damping'"):
        ActuatedArm(joint_damping=(-1.0, 0.0))
    with pytest.raises(ConfigError, match="substeps"):
        model.stepper(0.004, 0)


def test_motors_must_be_two_motor_parameters():
    with pytest.raises(ConfigError, match="'motors': expected two MotorParameters"):
        ActuatedArm(motors=(1.0, 2.0))
