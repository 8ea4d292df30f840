import json

import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import freqresp
from robust.sampled import DigitalLoop, sampled_loop, zoh

DT = 0.004  # the rig's sample time, thesis sec. 5.6


def _models(*names):
    return [ilcdata.load_model(n) for n in names]


def _max_pole(Cd, Gd, k=1.0):
    """Largest |z| of the closed loop of k C G, by python-control's own feedback."""
    return float(np.max(np.abs(control.feedback(k * control.ss(Cd) * control.ss(Gd), 1).poles())))


@pytest.fixture(scope="module")
def thesis_on_truth():
    C, G, W1, W2 = _models("thesis-controller", "thesis-g2", "thesis-w1", "thesis-w2")
    return sampled_loop(C, G, DT, W1, W2)


def test_thesis_controller_margins_at_4_ms(thesis_on_truth):
    # Issue 9, measured by the author on (4.5) at 4 ms: GM 27.7 at 478 rad/s, PM 100.4 deg
    # at 28.2 rad/s, min |1 + L| 0.909 at 113 rad/s (acceptance: within 2 %).
    loop = thesis_on_truth
    assert loop.stable and loop.discretization == "tustin"
    assert loop.gain_margin == pytest.approx(27.7, rel=0.02)
    assert loop.gain_margin_frequency == pytest.approx(478, rel=0.02)
    assert loop.phase_margin == pytest.approx(100.4, rel=0.02)
    assert loop.phase_margin_frequency == pytest.approx(28.2, rel=0.02)
    assert loop.modulus_margin == pytest.approx(0.909, rel=0.02)
    assert loop.modulus_margin_frequency == pytest.approx(113, rel=0.02)


def test_gain_margin_is_where_the_closed_loop_poles_leave_the_unit_circle(thesis_on_truth):
    # Bisection on the closed-loop poles of k L (python-control's feedback, sharing nothing with
    # the margin computation) brackets the gain margin.
    loop = thesis_on_truth
    Cd, Gd = control.c2d(ilcdata.load_model("thesis-controller"), DT, "tustin"), control.c2d(
        ilcdata.load_model("thesis-g2"), DT, "zoh")
    low, high = 1.0, 100.0
    assert _max_pole(Cd, Gd, low) < 1 < _max_pole(Cd, Gd, high)
    for _ in range(40):
        mid = np.sqrt(low * high)
        low, high = (mid, high) if _max_pole(Cd, Gd, mid) < 1 else (low, mid)
    # bisection to 1e-10 relative; the two ZOH/Tustin realizations agree to ~1e-9
    assert loop.gain_margin == pytest.approx(high, rel=1e-6)
    # at the margin L is real and negative: |L| = 1 / GM there
    L = freqresp(loop.controller, [loop.gain_margin_frequency])[0, 0, 0] * freqresp(
        loop.plant, [loop.gain_margin_frequency])[0, 0, 0]
    assert L.real == pytest.approx(-1 / loop.gain_margin, rel=1e-8) and abs(L.imag) < 1e-10


def test_phase_margin_and_modulus_margin_by_independent_evaluation(thesis_on_truth):
    loop = thesis_on_truth
    w = np.linspace(1.0, np.pi / DT, 200001)
    z = np.exp(1j * w * DT)
    Cd = control.c2d(ilcdata.load_model("thesis-controller"), DT, "tustin")
    Gd = control.c2d(ilcdata.load_model("thesis-g2"), DT, "zoh")
    L = Cd(z) * Gd(z)
    # a grid step of 0.004 rad/s near the minimum: the minimum to 1e-6 relative
    assert loop.modulus_margin == pytest.approx(np.min(np.abs(1 + L)), rel=1e-6)
    crossover = np.argmin(np.abs(np.abs(L) - 1))
    assert loop.phase_margin == pytest.approx(180 + np.degrees(np.angle(L[crossover])), abs=0.01)


def test_rp_curve_uses_tustin_weights_up_to_nyquist(thesis_on_truth):
    loop = thesis_on_truth
    assert loop.omega[-1] == pytest.approx(np.pi / DT) and loop.omega.size == 4000
    W1, W2 = (control.c2d(W, DT, "tustin") for W in _models("thesis-w1", "thesis-w2"))
    z = np.exp(1j * loop.omega[::97] * DT)
    Cd = control.c2d(ilcdata.load_model("thesis-controller"), DT, "tustin")
    Gd = control.c2d(ilcdata.load_model("thesis-g2"), DT, "zoh")
    L = Cd(z) * Gd(z)
    expected = np.abs(W1(z) / (1 + L)) + np.abs(W2(z) * L / (1 + L))
    np.testing.assert_allclose(loop.rp[::97], expected, rtol=1e-8)
    assert loop.rp_peak >= loop.rp.max()


def test_todays_continuous_design_is_unstable_at_4_ms(thesis_design):
    # Issue 9: the continuous design, Tustin-exported at 4 ms, destabilizes the sampled-data loop.
    design, _ = thesis_design
    loop = sampled_loop(design.controller, design.plant, DT, design.W1, design.W2)
    assert not loop.stable and loop.max_pole > 1.0
    assert loop.max_pole == pytest.approx(_max_pole(control.c2d(design.controller, DT, "tustin"),
                                                    control.c2d(design.plant, DT, "zoh")), rel=1e-8)


def test_zoh_is_step_invariant():
    G = ilcdata.load_model("thesis-g2")
    Gd = zoh(G, DT)
    t = np.arange(500) * DT
    step = control.step_response(G, t).outputs.reshape(-1)
    ours = control.forced_response(Gd, t, np.ones(t.size)).outputs.reshape(-1)
    np.testing.assert_allclose(ours, step, rtol=0, atol=1e-9 * np.abs(step).max())
    assert zoh(Gd, DT) is Gd


def test_a_discrete_controller_is_taken_as_it_is():
    C, G = _models("thesis-controller", "thesis-g2r")
    Cd = control.ss(control.c2d(C, DT, "tustin"))
    loop = sampled_loop(Cd, G, DT)
    assert loop.discretization == "discrete" and loop.rp is None and loop.rp_peak is None
    assert loop.max_pole == pytest.approx(sampled_loop(C, G, DT).max_pole, rel=1e-9)
    prewarped = sampled_loop(C, G, DT, prewarp=100.0)
    assert prewarped.discretization == "tustin prewarped at 100 rad/s"
    assert prewarped.gain_margin != pytest.approx(sampled_loop(C, G, DT).gain_margin, rel=1e-6)


def test_round_trip(thesis_on_truth):
    back = DigitalLoop.from_dict(json.loads(json.dumps(thesis_on_truth.to_dict())))
    assert back.summary() == thesis_on_truth.summary()
    np.testing.assert_array_equal(back.rp, thesis_on_truth.rp)
    np.testing.assert_array_equal(back.poles, thesis_on_truth.poles)


def test_bad_arguments():
    C, G, W1 = _models("thesis-controller", "thesis-g2", "thesis-w1")
    with pytest.raises(ConfigError, match="'W1' and 'W2': give both"):
        sampled_loop(C, G, DT, W1)
    with pytest.raises(ModelError, match="'C' is discrete with dt=0.01, but the loop samples at dt=0.004"):
        sampled_loop(control.c2d(C, 0.01), G, DT)
    with pytest.raises(ConfigError, match="up to the Nyquist frequency 785.398"):
        sampled_loop(C, G, DT, omega=np.linspace(1, 1000, 50))
    with pytest.raises(ConfigError, match="'omega'"):
        sampled_loop(C, G, DT, omega=[])
    with pytest.raises(ConfigError, match="'dt': expected a positive sample time"):
        sampled_loop(C, G, 0.0)
