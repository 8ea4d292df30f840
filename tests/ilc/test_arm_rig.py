"""The nonlinear arm as the rig, and the acceptance of issue 14 for its multi-channel identification:
the identified 2 x 2 plant against the arm's linearization about the circle's mid-point."""

import math

import control
import numpy as np
import pytest

from ilc.actuated_arm import ActuatedArm
from ilc.arm_rig import ARM_PD, arm_plant, arm_rig
from ilc.dynamics import ArmParameters
from ilc.linearize import circle_midpoint, linearize
from ilcbase.errors import ConfigError
from ilcbase.lti import freqresp
from sysid.mimo import controller_system, coupling, identify_mimo

OMEGA = np.logspace(-1, math.log10(30.0), 200)  # the acceptance band, rad/s
# The linear regime of the default arm: at these amplitudes its response differs from its
# linearization's by 0.1 % / 0.06 % (RMS); at the DAC-limited 0.8 / 1.5 deg by 0.7 % / 0.5 %.
LINEAR_AMPLITUDE = (0.1, 0.2)


def _linear_loop_response(record):
    """The linearization in the rig's digital loop, driven by the record's set-points."""
    L = linearize(q=record.operating_point()[0])
    T = control.feedback(control.c2d(L, record.dt, "zoh") * controller_system(ARM_PD, record.dt), np.eye(2))
    y0, _ = record.operating_point()
    out = control.forced_response(T, record.t, (record.r - y0).T).outputs.T
    return out + y0


def _deviation(record):
    y0, _ = record.operating_point()
    return np.sqrt(np.mean((_linear_loop_response(record) - record.y) ** 2, axis=0)) / np.std(record.y - y0, axis=0)


def test_arm_rests_at_the_circles_midpoint():
    rig = arm_rig()
    q0 = circle_midpoint()
    rec = rig.run(np.tile(q0, (100, 1)))
    np.testing.assert_allclose(rec.y, np.tile(q0, (100, 1)), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rec.u, 0.0)
    assert rec.columns == ("t", "r1", "r2", "u1", "u2", "y1", "y2")
    assert rec.metadata["controller"] == [pd.to_dict() for pd in ARM_PD]
    assert rec.metadata["source"]["truth"]["operating_point_deg"] == pytest.approx(list(q0))


def test_small_experiments_are_linear_and_larger_ones_show_the_nonlinearity():
    small = arm_rig().experiment("square", 4.0, amplitude=LINEAR_AMPLITUDE)
    large = arm_rig().experiment("square", 4.0, amplitude=(0.8, 1.5))
    d_small, d_large = _deviation(small), _deviation(large)
    assert np.all(d_small < 2e-3)
    # Coriolis terms and M(q2) grow with the swing: the deviation grows about in proportion
    assert np.all(d_large > 4.0 * d_small) and np.all(d_large < 0.02)


def test_one_joint_moves_the_other():
    rec = arm_rig().experiment("square", 4.0, channels=[1], amplitude=0.8)
    y0, _ = rec.operating_point()
    assert np.max(np.abs(rec.y[:, 1] - y0[1])) > 0.1  # deg; 0.18 deg against joint 1's 1.3 deg
    np.testing.assert_array_equal(rec.r[:, 1], y0[1])


def test_gravity_is_compensated_at_the_operating_point():
    model = ActuatedArm(arm=ArmParameters.from_bars(gravity=9.81))
    rig = arm_rig(model, q=[30.0, -60.0])
    rec = rig.run(np.tile([30.0, -60.0], (50, 1)))
    u0 = rig.plant.u0
    assert np.all(np.abs(u0) > 0.1)  # volts that hold the links against gravity
    np.testing.assert_allclose(rec.y, np.tile([30.0, -60.0], (50, 1)), rtol=0, atol=1e-10)
    np.testing.assert_allclose(rec.u, np.tile(u0, (50, 1)), rtol=0, atol=1e-9)
    assert rec.metadata["operating_point"]["u"] == pytest.approx(list(u0))


def test_a_faster_stepper_replaces_the_plain_python_one():
    calls = []

    def stepper(period, substeps):
        calls.append((period, substeps))
        return ActuatedArm().stepper(period, substeps)

    r = np.tile(circle_midpoint() + [0.5, 0.5], (100, 1))
    ours = arm_rig(stepper=stepper).run(r)
    assert calls == [(0.004, 4)]
    np.testing.assert_array_equal(ours.y, arm_rig().run(r).y)
    assert arm_plant().nstates == 4


@pytest.fixture(scope="module")
def identified():
    """identify_mimo on ideal-sensor records in the linear regime, generated here (about 4 s).

    Estimation: independent varying square waves on both joints, 16 s; validation: the square
    waves of 0.25 / 0.5 Hz, 8 s. No noise, no quantization: ARX at 4 ms on this stiff loop
    (|S11| = 6e-4 at 0.1 rad/s) needs the closed loop to ~1e-4, which encoder quantization
    already destroys (see the module's report figures).
    """
    est = arm_rig().experiment("varying", 16.0, amplitude=LINEAR_AMPLITUDE, seed=3, name="est")
    val = arm_rig().experiment("square", 8.0, amplitude=LINEAR_AMPLITUDE, name="val")
    return identify_mimo(est, val, "2:5")


def test_identified_plant_is_the_linearization_on_the_diagonal(identified):
    truth, found = freqresp(linearize(), OMEGA), freqresp(identified.plant, OMEGA)
    error_db = np.abs(20 * np.log10(np.abs(found) / np.abs(truth)))
    # issue 14 acceptance: within 2 dB over 0.1-30 rad/s on the diagonal (measured 1.5 / 0.1 dB)
    assert np.max(error_db[:, 0, 0]) < 2.0 and np.max(error_db[:, 1, 1]) < 2.0
    assert np.all(identified.validation.fit > 99.0)


def test_identified_coupling_where_it_matters(identified):
    L = linearize()
    truth, found = freqresp(L, OMEGA), freqresp(identified.plant, OMEGA)
    error_db = np.abs(20 * np.log10(np.abs(found) / np.abs(truth)))
    significant = coupling(L, OMEGA).ratio_db > -20.0  # |G_ij| / |G_ii| of the same output (row)
    # issue 14 acceptance: within 6 dB where the off-diagonal gain is above -20 dB of the diagonal
    # (G12 from about 0.2 rad/s up, measured 2.2 dB; G21 stays below -26 dB and is not judged)
    assert significant[:, 0, 1].sum() > 150 and not significant[:, 1, 0].any()
    assert np.max(error_db[:, 0, 1][significant[:, 0, 1]]) < 6.0


def test_coupling_of_the_default_arm():
    c = coupling(linearize(), np.logspace(-2, 2, 200))
    M = ActuatedArm().inertia(np.radians(circle_midpoint()))
    # high frequency: G ~ M^-1 K / s^2, so |G12 / G11| = m12 / m22 and |G21 / G22| = m12 / m11
    assert c.ratio[-1, 0, 1] == pytest.approx(M[0, 1] / M[1, 1], rel=1e-3)
    assert c.ratio[-1, 1, 0] == pytest.approx(M[0, 1] / M[0, 0], rel=1e-3)
    # the RGA of M^-1: lambda_11 = 1 / (1 - m12^2 / (m11 m22)), close to 1: weak two-way interaction
    lam = 1.0 / (1.0 - M[0, 1] ** 2 / (M[0, 0] * M[1, 1]))
    assert abs(c.rga[-1, 0, 0]) == pytest.approx(lam, rel=1e-3)
    assert np.all(np.abs(np.abs(np.diagonal(c.rga, axis1=1, axis2=2)) - 1.0) < 0.02)


def test_default_pd_loops_are_the_documented_ones():
    L = linearize()
    T = control.feedback(control.c2d(L, 0.004, "zoh") * controller_system(ARM_PD, 0.004), np.eye(2))
    s = np.log(np.asarray(T.poles(), complex)) / 0.004
    expected = [-4.16 + 4.67j, -4.16 - 4.67j, -12.58, -8.89, -9.90 + 13.59j, -9.90 - 13.59j]
    for pole in expected:  # the module docstring and data/README.md quote them to 0.1 rad/s
        assert np.min(np.abs(s - pole)) < 0.01
    assert np.min(-s.real / np.abs(s)) > 0.58


def test_arm_plant_needs_an_actuated_arm():
    with pytest.raises(ConfigError, match=r"'model': ArmParameters; expected an ActuatedArm"):
        arm_plant(ArmParameters.default())
