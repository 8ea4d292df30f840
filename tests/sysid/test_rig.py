"""The virtual rig: exact ZOH loop, seeded noise, quantization, saturation, friction."""

import math

import control
import numpy as np
import pytest
import scipy.signal

import ilcdata
from ilcbase.errors import ConfigError, ModelError
from sysid.controller import PDController
from sysid.excitation import square_wave
from sysid.fit import simulate
from sysid.rig import VirtualRig

G2 = ilcdata.load_model("thesis-g2")  # thesis eq. (4.5)
PD2 = PDController(1.5, 0.1, 30.0)  # thesis sec. 4.2, link 2


@pytest.fixture(scope="module")
def setpoint():
    return square_wave(2.0, 0.004, frequency=1.0)[1]


def test_plant_between_samples_is_exact_zoh(setpoint):
    rec = VirtualRig(G2, PD2).run(setpoint)
    # independent continuous-time simulation of G2 driven by the held DAC command
    num, den = G2.num[0][0], G2.den[0][0]
    _, y, _ = scipy.signal.lsim((num, den), rec.u, rec.t, interp=False)
    np.testing.assert_allclose(rec.y, y, rtol=0, atol=1e-9 * np.max(np.abs(y)))


def test_linear_rig_is_its_closed_loop(setpoint):
    rig = VirtualRig(G2, PD2)
    rec = rig.run(setpoint)
    np.testing.assert_allclose(rec.y, simulate(rig.closed_loop(), setpoint), rtol=0, atol=1e-9)
    # the controller output is C(z) applied to the error
    e = rec.r - rec.y
    np.testing.assert_allclose(rec.u, simulate(PD2.discrete(0.004), e), rtol=0, atol=1e-9)


def test_noise_is_seeded_and_of_the_given_size(setpoint):
    clean = VirtualRig(G2, PD2).run(setpoint).y
    a = VirtualRig(G2, PD2, noise_std=0.02, seed=5).run(setpoint)
    b = VirtualRig(G2, PD2, noise_std=0.02, seed=5).run(setpoint)
    np.testing.assert_array_equal(a.y, b.y)
    # the noise enters the loop too, so the difference is noise plus its small closed-loop echo
    assert np.std(a.y - clean) == pytest.approx(0.02, rel=0.1)


def test_quantization_and_saturation(setpoint):
    rec = VirtualRig(G2, PD2, quantum=0.02, saturation=10.0).run(setpoint)
    np.testing.assert_allclose(rec.y / 0.02, np.round(rec.y / 0.02), atol=1e-9)
    assert np.max(np.abs(rec.u)) == 10.0
    # brief: the PD kick of a 30 deg swing asks far more than the +-10 V DAC
    assert np.max(np.abs(VirtualRig(G2, PD2).run(setpoint).u)) > 100.0


def test_friction_holds_the_link_against_a_small_command():
    r = np.full(500, 0.05)  # PD asks at most (1.5 + 3) * 0.05 = 0.225 V
    assert np.all(VirtualRig(G2, PD2, friction=0.3).run(r).y == 0.0)
    assert np.max(np.abs(VirtualRig(G2, PD2).run(r).y)) > 0.01


def test_settling_time_of_the_rig():
    linear = VirtualRig(G2, PD2).settling_time(swing=30.0)
    saturated = VirtualRig(G2, PD2, saturation=10.0).settling_time(swing=30.0)
    # brief: about 0.47 s for the linear link-2 loop; saturation makes the swing slower
    assert linear == pytest.approx(0.46, abs=0.02)
    assert saturated > 1.5 * linear


def test_record_metadata_describes_the_experiment(setpoint):
    rec = VirtualRig(G2, PD2, noise_std=0.02, seed=3, description={"model": "thesis-g2"}).run(
        setpoint, name="x.csv", metadata={"link": 2})
    assert rec.metadata["controller"] == {"type": "pd", "kp": 1.5, "kd": 0.1, "fc": 30.0, "discretization": "tustin"}
    assert rec.metadata["source"]["rig"]["saturation"] is None
    assert rec.metadata["source"]["rig"]["seed"] == 3 and rec.metadata["link"] == 2
    assert rec.metadata["source"]["truth"] == {"model": "thesis-g2"}


def test_bad_rig_configurations():
    with pytest.raises(ModelError, match=r"'plant': discrete; the rig needs the continuous plant"):
        VirtualRig(control.c2d(G2, 0.004), PD2)
    with pytest.raises(ModelError, match=r"'plant': has direct feedthrough; expected a strictly proper plant"):
        VirtualRig(control.tf([1, 1], [1, 2]), PD2)
    with pytest.raises(ConfigError, match=r"rig 'noise_std': -0.1; expected a number >= 0"):
        VirtualRig(G2, PD2, noise_std=-0.1)
    with pytest.raises(ConfigError, match=r"'controller': TransferFunction; expected a PDController"):
        VirtualRig(G2, control.tf([1], [1]))
    with pytest.raises(ConfigError, match=r"'setpoint': expected a 1-D array of at least 2 finite samples"):
        VirtualRig(G2, PD2).run([1.0, math.nan])


def test_bad_rig_timing():
    with pytest.raises(ConfigError, match=r"rig: dt 0 and saturation inf; expected both positive"):
        VirtualRig(G2, PD2, dt=0)
    with pytest.raises(ConfigError, match=r"settling_time: swing -1, tolerance 0.02; expected swing > 0"):
        VirtualRig(G2, PD2).settling_time(swing=-1)
