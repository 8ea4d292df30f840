"""Decentralized design and its check on a coupled plant (robust.decentralized): mu reduces to
(5.1) for one joint, the sampled loop's poles, one design per joint, and the errors."""

import control
import numpy as np
import pytest

from ilcbase.errors import ModelError
from ilcbase.lti import freqresp
from robust.bilinear import tustin
from robust.decentralized import coupled_loop_poles, coupled_mu, decentralized_rilc, inner_closed

DT = 0.004
W1 = control.tf([1.0], [0.09, 1.0])
W2 = control.tf([0.01, 0.5], [0.005, 1.0])


def _joint(a, k):
    """k / (s (s + a)), a joint from volts to angle (integrator and one mechanical pole)."""
    return control.ss(control.tf([k], [1.0, a, 0.0]))


def _pd(kp, kd, dt=DT):
    return control.ss(control.c2d(control.tf([kd * 50.0 + kp, 50.0 * kp], [1.0, 50.0]), dt, "tustin"))


def test_mu_of_one_joint_is_the_robust_performance_condition():
    G, P = _joint(2.0, 40.0), _pd(1.0, 0.2)
    C = control.ss(control.c2d(control.tf([2.0, 4.0], [1.0, 0.5]), DT, "tustin"))
    omega = np.logspace(-1, np.log10(700.0), 80)
    mu = coupled_mu(G, P, C, W1, W2, DT, omega)
    T = inner_closed(G, P, DT)
    L = freqresp(T, omega)[:, 0, 0] * freqresp(C, omega)[:, 0, 0]
    w1, w2 = (freqresp(tustin(W, DT), omega)[:, 0, 0] for W in (W1, W2))
    expected = np.abs(w1 / (1 + L)) + np.abs(w2 * L / (1 + L))
    # M is rank one for a scalar Delta and a scalar performance block: mu = |M11| + |M22|
    # exactly; the bound is computed to mussv's rtol 1e-9, so 1e-6 is rounding-proof
    np.testing.assert_allclose(mu.upper, expected, rtol=1e-6)


def test_loop_poles_of_a_decoupled_plant_are_the_joints_own():
    G = [_joint(2.0, 40.0), _joint(5.0, 80.0)]
    P = [_pd(1.0, 0.2), _pd(0.6, 0.08)]
    C = [control.ss(control.c2d(control.tf([1.0, 1.0], [1.0, 2.0]), DT, "tustin")), control.ss([], [], [], [[0.5]], DT)]
    both = coupled_loop_poles(control.append(*G), control.append(*P), control.append(*C), DT)
    single = np.concatenate([coupled_loop_poles(g, p, c, DT) for g, p, c in zip(G, P, C)])
    np.testing.assert_allclose(np.sort_complex(both), np.sort_complex(single), atol=1e-9)
    assert np.abs(both).max() < 1.0


def test_coupling_raises_mu_above_the_decoupled_designs():
    """Coupling the two joints (an inertial cross term) moves mu of the same controller."""
    a, b = _joint(2.0, 40.0), _joint(5.0, 80.0)
    P = control.append(_pd(1.0, 0.2), _pd(0.6, 0.08))
    C = control.append(control.ss([], [], [], [[1.0]], DT), control.ss([], [], [], [[1.0]], DT))
    coupled = control.ss(control.tf([[[40.0], [-15.0]], [[-15.0], [80.0]]],
                                     [[[1.0, 2.0, 0.0], [1.0, 2.0, 30.0]], [[1.0, 2.0, 30.0], [1.0, 5.0, 0.0]]]))
    omega = np.logspace(-1, np.log10(700.0), 60)
    decoupled = coupled_mu(control.append(a, b), P, C, W1, W2, DT, omega)
    joined = coupled_mu(coupled, P, C, W1, W2, DT, omega)
    assert joined.peak > decoupled.peak * 1.01


def test_one_design_per_joint():
    plants = [inner_closed(_joint(2.0, 40.0), _pd(1.0, 0.2), DT), inner_closed(_joint(5.0, 80.0), _pd(0.6, 0.08), DT)]
    grid = np.logspace(-1, np.log10(700.0), 50)
    design = decentralized_rilc(plants, W1, W2, dt=DT, max_iterations=2, omega=grid, omega_check=grid)
    assert len(design.designs) == 2 and design.controller.ninputs == 2 and design.controller.dt == DT
    for d, peak in zip(design.designs, design.peaks):
        assert d.dt == DT and peak == d.performance.peak
    # the block-diagonal controller is the two designs side by side
    F = freqresp(design.controller, grid)
    np.testing.assert_allclose(F[:, 0, 0], freqresp(design.designs[0].controller, grid)[:, 0, 0], rtol=1e-9)
    assert np.all(F[:, 0, 1] == 0)
    again = type(design).from_dict(design.to_dict())
    assert again.peaks == design.peaks


def test_errors():
    G, P = _joint(2.0, 40.0), _pd(1.0, 0.2)
    with pytest.raises(ModelError, match="'inner': expected a discrete system at dt = 0.004"):
        inner_closed(G, _pd(1.0, 0.2, dt=0.01), DT)
    with pytest.raises(ModelError, match="expected square systems of one size"):
        inner_closed(control.append(G, G), P, DT)
    with pytest.raises(ModelError, match="'W1': 3 weights for 2 joints"):
        decentralized_rilc([G, G], [W1, W1, W1], W2, dt=DT)
