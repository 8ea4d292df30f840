import numpy as np
import pytest

from ilc import _kernels
from ilc.actuated_arm import PARAMETER_LAYOUT, ActuatedArm
from ilc.dynamics import ArmParameters
from ilc.motor import MotorParameters

RNG = np.random.default_rng(13)


def _random_arm(rng, gravity=0.0) -> ActuatedArm:
    """Bar masses and inertias +-20 %, motor constants +-10 %, some joint friction."""
    base, motor = ArmParameters.default(), MotorParameters()
    f = rng.uniform(0.8, 1.2, 4)
    arm = ArmParameters(base.a1, base.a2, base.m1 * f[0], base.m2 * f[1], base.lc1, base.lc2, base.I1 * f[2],
                        base.I2 * f[3], gravity)
    motors = tuple(MotorParameters(resistance=motor.resistance * rng.uniform(0.9, 1.1),
                                   torque_constant=motor.torque_constant * rng.uniform(0.9, 1.1)) for _ in range(2))
    return ActuatedArm(arm=arm, motors=motors, joint_damping=tuple(rng.uniform(0.0, 0.05, 2)))


@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_compiled_arm_step_equals_the_python_stepper(gravity):
    # The kernel does the reference's floating-point operations in the same order (no
    # fastmath, no fused multiply-add) with the same libm, so the two agree to rounding;
    # 1e-12 relative over 100 held periods leaves room for a libm that rounds differently.
    model = _random_arm(RNG, gravity)
    p, step = model.parameter_vector(), model.stepper(0.004, 4)
    volts = RNG.uniform(-3.0, 3.0, (100, 2))
    x0 = np.array([-0.3, 1.2, 0.4, -0.2])
    ref, x = [tuple(x0)], tuple(x0)
    for V in volts:
        x = step(*x, *V)
        ref.append(x)
    ours = _kernels.arm_response(x0, volts, p, 0.001, 4)
    np.testing.assert_allclose(ours, ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))
    one = _kernels.arm_step(*x0, *volts[0], p, 0.001, 4)
    np.testing.assert_array_equal(one, ours[1])


def test_parameter_sets_are_data_not_recompilations():
    x0 = (0.1, 0.9, 0.0, 0.0)
    _kernels.arm_step(*x0, 1.0, -1.0, ActuatedArm().parameter_vector(), 0.001, 4)
    compiled = list(_kernels.arm_step.signatures)
    ends = [_kernels.arm_step(*x0, 1.0, -1.0, _random_arm(RNG).parameter_vector(), 0.001, 4) for _ in range(5)]
    assert _kernels.arm_step.signatures == compiled
    assert len({e[1] for e in ends}) == 5    # and each set is really a different arm


def test_parameter_vector_layout():
    model = ActuatedArm(arm=ArmParameters.from_bars(gravity=9.81), joint_damping=(0.01, 0.02))
    p = dict(zip(PARAMETER_LAYOUT, model.parameter_vector()))
    M0 = model.inertia(np.zeros(2))     # M(0) + J_r = [[p1 + 2 p2 + j1, p3 + p2], [., p3 + j2]]
    assert p["p1"] + 2 * p["p2"] + p["j1"] == pytest.approx(M0[0, 0], rel=1e-14)
    assert p["p3"] + p["p2"] == pytest.approx(M0[0, 1], rel=1e-14)
    assert p["p3"] + p["j2"] == pytest.approx(M0[1, 1], rel=1e-14)
    np.testing.assert_array_equal([p["k1"], p["k2"]], model.gains)
    np.testing.assert_array_equal([p["b1"], p["b2"]], model.damping)
    # gravity torque at q = 0: G = (g1 + g2, g2)
    G0 = model.acceleration(np.zeros(2), np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(M0 @ G0, -np.array([p["g1"] + p["g2"], p["g2"]]), rtol=1e-12)
