"""MIMO mu design (robust.mimo_design): the generalized plant is the interconnection whose mu
robust.coupled_mu reports, the loop is stable, the reduction is judged by mu, the result
round-trips, and the errors."""

import json

import control
import numpy as np
import pytest

from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import freqresp
from robust import MimoDesign, coupled_loop_poles, coupled_mu, inner_closed, mimo_rilc
from robust.decentralized import _interconnection
from robust.lft import lft_lower
from robust.mimo_design import mimo_generalized_plant
from robust.mussv import mussv

DT = 0.01   # a slower loop than the arm's 4 ms, on a plant of our own making
W1 = control.tf([1.0], [0.09, 1.0])
W2 = control.tf([0.01, 0.5], [0.005, 1.0])
OMEGA = np.logspace(-1, np.log10(0.9 * np.pi / DT), 16)
CHECK = np.logspace(-1, np.log10(np.pi / DT), 60)


def _coupled_plant():
    """Two first-order joints with cross-coupling 0.3 and 0.2 (DC), ZOH at DT: 4 states."""
    G = control.tf([[[1.0], [0.3]], [[0.2], [1.5]]], [[[0.05, 1.0], [0.1, 1.0]], [[0.08, 1.0], [0.03, 1.0]]])
    return control.c2d(control.ss(G), DT, "zoh")


@pytest.fixture(scope="module")
def design():
    return mimo_rilc(_coupled_plant(), W1, W2, dt=DT, omega=OMEGA, omega_check=CHECK, max_iterations=2,
                     max_dfit_order=1)


def test_generalized_plant_closes_to_the_coupled_interconnection():
    T = _coupled_plant()
    K = control.ss(control.c2d(control.tf([2.0, 4.0], [1.0, 0.5]), DT, "tustin")) * np.eye(2)
    K = control.ss(K.A, K.B, K.C, K.D + np.array([[0.0, 0.3], [-0.2, 0.0]]), DT)
    N = lft_lower(mimo_generalized_plant(T, (W1, W1), (W2, W2), DT), K)
    # two routes to the same rational matrix (state-space LFT and frequency-wise formula):
    # agreement to rounding of the matrix inverses, scale ~1
    np.testing.assert_allclose(freqresp(N, CHECK), _interconnection(T, K, W1, W2, DT, CHECK), rtol=1e-9, atol=1e-12)


def test_design_is_stable_and_its_mu_is_the_coupled_mu(design):
    T = _coupled_plant()
    loop = control.feedback(T * design.controller, np.eye(2))
    radius = np.abs(np.linalg.eigvals(loop.A)).max()
    assert radius < 1.0 and design.loop_radius == pytest.approx(radius, rel=1e-12)
    # the reported mu is that of the coupled interconnection with the controller used
    mu = mussv(_interconnection(T, design.controller, W1, W2, DT, CHECK), [[1, 1], [1, 1], [2, 2]], CHECK)
    np.testing.assert_allclose(design.mu.upper, mu.upper, rtol=1e-12)
    assert design.mu_peak == pytest.approx(float(mu.peak), rel=1e-12)


def test_reduced_controller_is_the_lowest_order_within_the_tolerance(design):
    assert design.order == design.reduced_order < design.full.nstates
    assert design.mu_peak <= design.mu_peak_full * (1 + design.reduce_rtol)
    assert [r.order for r in design.reductions][-1] == design.order
    for r in design.reductions[:-1]:
        assert not r.stabilizing or r.peak > design.mu_peak_full * (1 + design.reduce_rtol)
    # the D-K iteration must have improved on its first K-step (D = I)
    assert design.synthesis.history[-1].mu_peak < design.synthesis.history[0].mu_peak


def test_result_round_trips_through_json(design):
    back = MimoDesign.from_dict(json.loads(json.dumps(design.to_dict())))
    assert back.to_dict() == design.to_dict()
    np.testing.assert_array_equal(back.controller.A, design.controller.A)
    assert back.controller.dt == DT and back.order == design.order and back.mu_peak == design.mu_peak


def test_arm_linearization_one_k_step_is_stable_at_4_ms():
    from ilc import linearize
    from ilc.arm_rig import ARM_PD
    from sysid import controller_system

    dt = 0.004
    L, P = linearize(), controller_system(ARM_PD, dt)
    T = inner_closed(L, P, dt)
    check = np.logspace(-2, np.log10(0.999 * np.pi / dt), 50)
    d = mimo_rilc(T, W1, W2, dt=dt, omega=np.logspace(-2, np.log10(0.98 * np.pi / dt), 16), omega_check=check,
                  max_iterations=1)
    assert np.abs(coupled_loop_poles(L, P, d.controller, dt)).max() < 1.0
    # the design's mu and robust.coupled_mu's are one figure (same plant, same interconnection)
    assert d.mu_peak == pytest.approx(coupled_mu(L, P, d.controller, W1, W2, dt, check).peak, rel=1e-9)


@pytest.mark.parametrize("T, options, error, match", [
    (control.ss(control.tf([1.0], [1.0, -0.5], DT)), {}, ModelError, "square plant of at least 2"),
    (control.ss(control.tf([[[1.0], [0.0]], [[0.0], [1.0]]], [[[1.0, 1.0], [1.0]], [[1.0], [1.0, 1.0]]])), {},
     ModelError, "discrete at dt"),
    (control.ss(np.diag([1.2, 0.5]), np.eye(2), np.eye(2), 0 * np.eye(2), DT), {}, ModelError, "not stable"),
    (None, {"dt": -1.0}, ConfigError, "'dt'"),
    (None, {"max_reduced_order": -1}, ConfigError, "max_reduced_order"),
    (None, {"W1": [W1, W1, W1]}, ModelError, "3 weights for 2 joints"),
    (None, {"W2": control.tf([1.0, 0.0], [1.0])}, ModelError, "improper"),
])
def test_bad_input_is_named(T, options, error, match):
    args = {"dt": DT, "W1": W1, "W2": W2, **options}
    with pytest.raises(error, match=match):
        mimo_rilc(_coupled_plant() if T is None else T, args.pop("W1"), args.pop("W2"), **args)
