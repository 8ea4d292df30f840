"""The nonlinear virtual rig: the linear rig's loop around any plant x' = f(x, u), y = h(x)."""

import math

import control
import numpy as np
import pytest

from ilcbase.errors import ConfigError, ModelError
from sysid.controller import PDController
from sysid.nonlinear_rig import NonlinearPlant, NonlinearRig
from sysid.rig import VirtualRig

PD = PDController(0.6, 0.08, 30.0)
# a motor-like link, 150 / (s (s + 0.7)) deg/V, as a state-space model x = (angle, rate)
A1 = np.array([[0.0, 1.0], [0.0, -0.7]])
B1 = np.array([[0.0], [150.0]])


def _linear_plant(A, B, C, **options):
    A, B, C = (np.asarray(M, float) for M in (A, B, C))
    return NonlinearPlant(lambda x, u: A @ x + B @ u, lambda x: C @ np.asarray(x), A.shape[0], B.shape[1],
                          C.shape[0], **options)


def _coupled():
    """Two such links with inertial coupling (a 2 x 2 plant, 4 states)."""
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [np.zeros((2, 2)), -0.7 * np.eye(2)]])
    B = np.vstack([np.zeros((2, 2)), [[150.0, -20.0], [-20.0, 120.0]]])
    C = np.hstack([np.eye(2), np.zeros((2, 2))])
    return A, B, C


def test_linear_plant_matches_the_exact_zoh_rig():
    plant = _linear_plant(A1, B1, [[1.0, 0.0]])
    r = np.r_[np.zeros(10), np.full(400, 2.0), np.full(400, -1.0)]
    ours = NonlinearRig(plant, [PD]).run(r)
    exact = VirtualRig(control.ss(A1, B1, [[1.0, 0.0]], 0), PD).run(r)
    # RK4 with 1 ms steps on a 0.7 rad/s / 12 rad/s loop: local error ~ (h w)^5, far below 1e-8 deg
    np.testing.assert_allclose(ours.y[:, 0], exact.y, rtol=0, atol=1e-8)
    np.testing.assert_allclose(ours.u[:, 0], exact.u, rtol=0, atol=1e-7)
    assert ours.columns == ("t", "r1", "u1", "y1")


def test_each_channel_of_a_decoupled_plant_is_its_own_siso_loop():
    A = np.block([[A1, np.zeros((2, 2))], [np.zeros((2, 2)), 0.5 * A1]])
    B = np.block([[B1, np.zeros((2, 1))], [np.zeros((2, 1)), B1]])
    C = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    pds = (PDController(1.0, 0.1, 20.0), PD)
    rig = NonlinearRig(_linear_plant(A, B, C), pds)
    rec = rig.experiment("square", 2.0, frequency=1.0, amplitude=(1.0, 3.0))
    for j, (Aj, pd) in enumerate(((A1, pds[0]), (0.5 * A1, pds[1]))):
        alone = VirtualRig(control.ss(Aj, B1, [[1.0, 0.0]], 0), pd).run(rec.r[:, j])
        np.testing.assert_allclose(rec.y[:, j], alone.y, rtol=0, atol=1e-8)


def test_square_setpoints_on_all_channels_are_uncorrelated_at_every_lag():
    rig = NonlinearRig(_linear_plant(*_coupled()), [PD, PD])
    r, excitation = rig.setpoint("square", 8.0, amplitude=(0.8, 1.5))
    assert [excitation["channels"][j]["frequency_hz"] for j in ("1", "2")] == [0.25, 0.5]
    a, b = r[:, 0] - r[:, 0].mean(), r[:, 1] - r[:, 1].mean()
    cross = np.fft.ifft(np.fft.fft(a) * np.conj(np.fft.fft(b))).real  # circular, all lags over 2 periods of 0.25 Hz
    # disjoint odd harmonics (0.25 (2k+1) vs 0.5 (2k+1) Hz): zero up to rounding of the FFT
    assert np.max(np.abs(cross)) < 1e-9 * np.linalg.norm(a) * np.linalg.norm(b)
    assert set(np.unique(r[:, 0])) == {-0.8, 0.8} and set(np.unique(r[:, 1])) == {-1.5, 1.5}


def test_one_channel_at_a_time_holds_the_other_at_the_operating_point():
    x0 = np.array([10.0, -20.0, 0.0, 0.0])
    rig = NonlinearRig(_linear_plant(*_coupled(), x0=x0), [PD, PD])
    rec = rig.experiment("square", 4.0, channels=[2], amplitude=1.0)
    np.testing.assert_array_equal(rec.r[:, 0], 10.0)
    assert set(np.unique(rec.r[:, 1])) == {-21.0, -19.0}
    assert np.max(np.abs(rec.y[:, 0] - 10.0)) > 0.05  # the coupling moves output 1
    assert rec.metadata["operating_point"] == {"y": [10.0, -20.0], "u": [0.0, 0.0]}
    assert rec.metadata["source"]["excitation"]["channels"].keys() == {"2"}


def test_varying_setpoints_use_each_channels_settling_time_and_own_seed():
    rig = NonlinearRig(_linear_plant(*_coupled()), [PDController(1.0, 0.1, 20.0), PD])
    r, excitation = rig.setpoint("varying", 8.0, amplitude=1.0, seed=5)
    detail = excitation["channels"]
    assert detail["1"]["seed"] == 6 and detail["2"]["seed"] == 7
    for j, column in ((1, r[:, 0]), (2, r[:, 1])):
        widths = np.diff(np.flatnonzero(np.diff(column) != 0)) * rig.dt
        assert np.all(widths >= 1.5 * detail[str(j)]["settling_time_s"] - rig.dt)
    assert abs(np.corrcoef(r[:, 0], r[:, 1])[0, 1]) < 0.3


def test_settling_time_matches_the_linear_rig():
    plant = _linear_plant(A1, B1, [[1.0, 0.0]])
    ours = NonlinearRig(plant, [PD]).settling_time(1, swing=30.0)
    linear = VirtualRig(control.ss(A1, B1, [[1.0, 0.0]], 0), PD).settling_time(swing=30.0)
    assert ours == pytest.approx(linear, abs=0.0041)


def test_noise_quantization_and_saturation():
    plant = _linear_plant(A1, B1, [[1.0, 0.0]])
    r = np.r_[np.zeros(5), np.full(300, 10.0)]
    a = NonlinearRig(plant, [PD], noise_std=0.02, seed=5).run(r)
    b = NonlinearRig(plant, [PD], noise_std=0.02, seed=5).run(r)
    np.testing.assert_array_equal(a.y, b.y)
    clean = NonlinearRig(plant, [PD]).run(r)
    assert np.std(a.y[:, 0] - clean.y[:, 0]) == pytest.approx(0.02, rel=0.15)
    rec = NonlinearRig(plant, [PD], quantum=0.01, saturation=10.0).run(r)
    np.testing.assert_allclose(rec.y / 0.01, np.round(rec.y / 0.01), atol=1e-9)
    assert np.max(np.abs(rec.u)) == 10.0 and np.max(np.abs(clean.u)) > 20.0
    assert rec.metadata["source"]["rig"]["saturation"] == 10.0


def test_plant_stepper_replaces_the_rigs_rk4():
    calls = []
    f = lambda x, u: A1 @ np.asarray(x) + B1 @ np.asarray(u)  # noqa: E731

    def stepper(period, substeps):
        calls.append((period, substeps))
        Ad = control.c2d(control.ss(A1, B1, [[1.0, 0.0]], 0), period, "zoh")
        return lambda x, u: tuple(np.asarray(Ad.A) @ np.asarray(x) + np.asarray(Ad.B) @ np.asarray(u))

    r = np.r_[np.zeros(5), np.full(200, 5.0)]
    fast = NonlinearRig(NonlinearPlant(f, lambda x: [x[0]], 2, 1, 1, stepper=stepper), [PD], substeps=2).run(r)
    rk4 = NonlinearRig(NonlinearPlant(f, lambda x: [x[0]], 2, 1, 1), [PD]).run(r)
    assert calls == [(0.004, 2)]
    np.testing.assert_allclose(fast.y, rk4.y, rtol=0, atol=1e-8)
    assert fast.metadata["source"]["rig"]["plant_integration"].startswith("plant stepper")


def test_general_discrete_controller_and_its_sidecar():
    plant = _linear_plant(*_coupled())
    K = control.append(*(control.ss(PD.discrete(0.004)) for _ in range(2)))
    r = np.r_[np.zeros((5, 2)), np.tile([1.0, -1.0], (200, 1))]
    by_system = NonlinearRig(plant, K).run(r)
    by_pd = NonlinearRig(plant, [PD, PD]).run(r)
    np.testing.assert_allclose(by_system.y, by_pd.y, rtol=0, atol=1e-12)
    assert by_system.metadata["controller"]["type"] == "lti"
    assert by_pd.metadata["controller"][0] == PD.to_dict()


def test_plant_not_at_rest_is_refused():
    with pytest.raises(ModelError, match=r"f\(x0, u0\) = .* is not zero; the plant is not at rest"):
        _linear_plant(A1, B1, [[1.0, 0.0]], x0=[0.0, 1.0])
    # a gravity-like constant torque held by u0 is at rest
    plant = NonlinearPlant(lambda x, u: np.array([x[1], -0.7 * x[1] + 150.0 * (u[0] - 0.2)]), lambda x: [x[0]], 2, 1,
                           1, u0=[0.2])
    rec = NonlinearRig(plant, [PD]).run(np.zeros(50))
    np.testing.assert_allclose(rec.y, 0.0, atol=1e-12)
    np.testing.assert_allclose(rec.u, 0.2, atol=1e-12)


def test_errors_name_the_argument():
    plant = _linear_plant(*_coupled())
    rig = NonlinearRig(plant, [PD, PD])
    with pytest.raises(ConfigError, match=r"'setpoint': shape \(10, 3\); expected \(samples >= 2, 2\)"):
        rig.run(np.zeros((10, 3)))
    with pytest.raises(ConfigError, match=r"'signal': 'sine'; expected one of square, varying"):
        rig.setpoint("sine", 1.0)
    with pytest.raises(ConfigError, match=r"'channel': 3; expected 1..2"):
        rig.setpoint("square", 1.0, channels=[3])
    with pytest.raises(ConfigError, match=r"'amplitude': -1.0; expected one positive value or 2"):
        rig.setpoint("square", 1.0, amplitude=-1.0)
    with pytest.raises(ConfigError, match=r"'controllers': 1 PD controllers for a plant with 2 inputs and 2 outputs"):
        NonlinearRig(plant, [PD])
    with pytest.raises(ModelError, match=r"'controller': discrete with dt = 0.01 s; expected dt = 0.004 s"):
        NonlinearRig(plant, control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.eye(2), 0.01))
    with pytest.raises(ConfigError, match=r"rig 'quantum': -1; expected a number >= 0"):
        NonlinearRig(plant, [PD, PD], quantum=-1)
    with pytest.raises(ConfigError, match=r"plant 'x0'"):
        _linear_plant(*_coupled(), x0=[0.0])
    with pytest.raises(ConfigError, match=r"settling_time: output 1 has not settled within hold = 0.05 s"):
        rig.settling_time(1, hold=0.05)
    assert math.isinf(rig.saturation) and rig.settings()["saturation"] is None


def test_plant_and_rig_validation():
    f, h = (lambda x, u: np.zeros(2)), (lambda x: [x[0]])
    with pytest.raises(ConfigError, match=r"plant 'nstates': 0; expected a whole number >= 1"):
        NonlinearPlant(f, h, 0, 1, 1)
    with pytest.raises(ConfigError, match=r"'dynamics' and 'output' must be callables"):
        NonlinearPlant(None, h, 2, 1, 1)
    with pytest.raises(ConfigError, match=r"plant 'stepper': expected a callable"):
        NonlinearPlant(f, h, 2, 1, 1, stepper=3)
    with pytest.raises(ModelError, match=r"f\(x0, u0\) has 2 entries and h\(x0\) 1; expected 3 states and 1 outputs"):
        NonlinearPlant(f, h, 3, 1, 1)
    plant = _linear_plant(A1, B1, [[1.0, 0.0]])
    with pytest.raises(ConfigError, match=r"'plant': str; expected a NonlinearPlant"):
        NonlinearRig("arm", [PD])
    with pytest.raises(ConfigError, match=r"rig 'substeps': 0; expected a whole number >= 1"):
        NonlinearRig(plant, [PD], substeps=0)
    with pytest.raises(ConfigError, match=r"rig: dt 0.0 and saturation"):
        NonlinearRig(plant, [PD], dt=0.0)
    with pytest.raises(ModelError, match=r"'controllers': 1 outputs x 2 inputs; expected 1 x 1"):
        NonlinearRig(plant, control.ss([], [], [], [[1.0, 1.0]], 0.004))
    with pytest.raises(ConfigError, match=r"'controllers': expected PDController objects"):
        NonlinearRig(plant, ["pd"])
    with pytest.raises(ConfigError, match=r"'duration': 0.004 s at dt 0.004 s; expected at least 2 samples"):
        NonlinearRig(plant, [PD]).setpoint("square", 0.004)
