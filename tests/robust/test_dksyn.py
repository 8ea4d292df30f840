import json

import control
import numpy as np
import pytest

import robust.dksyn as dksyn_module
from ilcbase.errors import ConfigError, DesignError, ModelError
from ilcbase.lti import freqresp
from robust import lft_lower, mussv
from robust.dksyn import DKIteration, MusynResult, musyn

BLOCKS = [[1, 1], [1, 1], [2, 2]]   # diag(delta_1, delta_2) input uncertainty, 2x2 performance
OMEGA = np.logspace(-3, 3, 61)      # the book's grid

# Skogestad & Postlethwaite, Multivariable Feedback Control, 2nd ed. (Wiley, 2005),
# sec. 8.12.4, Table 8.2: peak mu of the D-K iteration on the distillation column, iterations
# 1-3 with 4th-order D-fits (the book's script Sec8_124old.m prints the same: 1.1818, 1.0238,
# 1.0189). Printed to 4-5 digits; the acceptance is "within 3 % or lower".
PUBLISHED_MU = (1.1818, 1.0238, 1.0189)


@pytest.fixture(scope="module")
def distillation_design(distillation):
    history = []
    result = musyn(distillation, 2, 2, BLOCKS, OMEGA, max_iterations=3, patience=3, callback=history.append)
    return result, history


def test_distillation_matches_the_published_dk_iteration(distillation_design):
    result, history = distillation_design
    assert [it.index for it in history] == [1, 2, 3]
    for it, published in zip(result.history, PUBLISHED_MU):
        assert it.mu_peak <= 1.03 * published
    assert result.mu_peak_check <= 1.03 * PUBLISHED_MU[-1]
    assert result.stop_reason == "max_iterations"
    # D = I in the first K-step: the controller has the plant's 6 states.
    assert result.history[0].d_orders == (0, 0) and result.history[0].controller_order == 6


def test_result_carries_its_own_evidence(distillation_design, distillation):
    result, _ = distillation_design
    best = result.history[result.best_iteration - 1]
    assert result.mu_peak == best.mu_peak == min(it.mu_peak for it in result.history)
    # The closed loop stored is F_l(P, K) and its mu is what the result says.
    N = lft_lower(distillation, result.controller)
    np.testing.assert_allclose(freqresp(N, OMEGA), freqresp(result.closed_loop, OMEGA), rtol=1e-9, atol=1e-12)
    recomputed = mussv(freqresp(N, result.omega_check), BLOCKS, result.omega_check)
    np.testing.assert_allclose(recomputed.upper, result.mu_upper_check, rtol=1e-7)
    assert np.all(result.mu_lower_check <= result.mu_upper_check * (1 + 1e-9))
    # ||D N D^-1||_inf over all frequencies bounds mu everywhere, the check grid included.
    assert result.scaled_norm >= result.mu_peak_check * (1 - 1e-9)
    assert np.all(np.linalg.eigvals(result.closed_loop.A).real < 0)
    assert result.controller.nstates == best.controller_order
    for it in result.history:
        # mu <= sigma(D N D^-1) <= ||D N D^-1||_inf at every frequency, for the D this K-step used
        assert it.mu_peak <= it.scaled_norm * (1 + 1e-9)
    for it in result.history[1:]:
        # the pointwise bound is the optimum over D at each frequency: a fitted D cannot beat it
        assert it.fit_peak >= it.pointwise_peak * (1 - 1e-9) and len(it.fit_errors) == 2
    assert result.history[0].fit_peak is None and result.history[0].fit_errors == ()
    assert len(result.scalings) == 2 and all(f.order == best.d_orders[0] for f in result.scalings)


def test_round_trip(distillation_design):
    result, _ = distillation_design
    back = MusynResult.from_dict(json.loads(json.dumps(result.to_dict())))
    assert back.history == result.history and back.stop_reason == result.stop_reason
    np.testing.assert_array_equal(back.mu_upper_check, result.mu_upper_check)
    np.testing.assert_array_equal(back.controller.A, result.controller.A)
    assert back.scalings[0].gain == result.scalings[0].gain


def test_stops_at_the_target_and_when_stalled(thesis_mq):
    omega = np.logspace(-3, 5, 100)
    reached = musyn(thesis_mq, 1, 1, [[1, 1], [1, 1]], omega, target=0.59)
    assert reached.stop_reason == "target" and reached.mu_peak < 0.59 and reached.target_met
    assert len(reached.history) == 2
    # A stall tolerance of 50 % counts the second iteration's gain (0.60 -> 0.58) as no gain.
    stalled = musyn(thesis_mq, 1, 1, [[1, 1], [1, 1]], omega, stall_rtol=0.5, patience=1)
    assert stalled.stop_reason == "stalled" and len(stalled.history) == 2
    assert stalled.best_iteration == 2


def test_fixed_fit_order(thesis_mq):
    result = musyn(thesis_mq, 1, 1, [[1, 1], [1, 1]], np.logspace(-3, 5, 100), dfit_order=3, max_iterations=3)
    assert [it.d_orders for it in result.history] == [(0,), (3,), (3,)]
    assert all(it.candidates == 1 for it in result.history)
    # Q has the 5 states of M_Q plus 2 x 3 of the scaling and its inverse.
    assert [it.controller_order for it in result.history] == [5, 11, 11]


def _repeated_scalar_plant():
    """Two plant channels with one shared relative input error delta (a repeated scalar [2, 0]):
    G = diag(1/(s+1), 2/(s+3)), u -> u + d with d = delta w_I u, w_I = 0.3; performance
    w_P e, w_P = 0.5/(s + 0.05). Inputs [d (2), r (2), u (2)], outputs [w_I u (2), w_P e (2),
    e (2)], e = r - G (u + d). States: the two plant lags, then the two w_P filters."""
    A = np.diag([-1.0, -3.0, -0.05, -0.05])
    A[2, 0] = A[3, 1] = -1.0
    B = np.zeros((4, 6))
    B[0, 0] = B[0, 4] = 1.0
    B[1, 1] = B[1, 5] = 2.0
    B[2, 2] = B[3, 3] = 1.0
    C = np.zeros((6, 4))
    C[2, 2] = C[3, 3] = 0.5
    C[4, 0] = C[5, 1] = -1.0
    D = np.zeros((6, 6))
    D[0, 4] = D[1, 5] = 0.3
    D[4, 2] = D[5, 3] = 1.0
    return control.ss(A, B, C, D)


def test_repeated_scalar_block_is_scaled_diagonally_and_bounded_correctly():
    P = _repeated_scalar_plant()
    blocks = [[2, 0], [2, 2]]
    omega = np.logspace(-3, 2, 60)
    result = musyn(P, 2, 2, blocks, omega, max_iterations=3)
    assert len(result.scalings) in (0, 2)            # one scalar fit per diagonal entry
    N = lft_lower(P, result.controller)
    full = mussv(freqresp(N, result.omega_check), blocks, result.omega_check)
    split = mussv(freqresp(N, result.omega_check), [[1, 1], [1, 1], [2, 2]], result.omega_check)
    np.testing.assert_allclose(result.mu_upper_check, full.upper, rtol=1e-7)
    # Full scalings of the repeated block bound mu no worse than diagonal ones.
    assert np.all(full.upper <= split.upper * (1 + 1e-7))
    assert result.scaled_norm >= result.mu_peak_check * (1 - 1e-9)


def test_a_failing_k_step_after_the_first_keeps_the_best(thesis_mq, monkeypatch):
    real = dksyn_module.hinf_synthesis
    calls = {"n": 0}

    def flaky(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 1:
            raise DesignError("SB10AD failed at gamma=0.5 (info 5): SVD did not converge")
        return real(*args, **kwargs)

    monkeypatch.setattr(dksyn_module, "hinf_synthesis", flaky)
    result = musyn(thesis_mq, 1, 1, [[1, 1], [1, 1]], np.logspace(-3, 5, 100))
    assert result.stop_reason.startswith("K-step failed: SB10AD failed")
    assert result.best_iteration == 1 and len(result.history) == 1


def test_bad_problems_are_rejected(thesis_mq):
    omega = np.logspace(-3, 5, 50)
    with pytest.raises(ModelError, match=r"'blocks' \[\[1, 1\], \[2, 2\]\] close a 3x3 matrix, but P .* leaves 2 outputs x 2 inputs"):
        musyn(thesis_mq, 1, 1, [[1, 1], [2, 2]], omega)
    with pytest.raises(ConfigError, match="'omega': expected at least 8 finite positive frequencies"):
        musyn(thesis_mq, 1, 1, [[1, 1], [1, 1]], omega[:5])
    with pytest.raises(ConfigError, match="'omega_check': expected strictly increasing"):
        musyn(thesis_mq, 1, 1, [[1, 1], [1, 1]], omega, omega_check=omega[::-1])
    with pytest.raises(ConfigError, match="'max_iterations': expected a positive integer, got 0"):
        musyn(thesis_mq, 1, 1, [[1, 1], [1, 1]], omega, max_iterations=0)
    with pytest.raises(ConfigError, match="'dfit_order': expected a nonnegative integer or 'auto', got -1"):
        musyn(thesis_mq, 1, 1, [[1, 1], [1, 1]], omega, dfit_order=-1)
    with pytest.raises(ConfigError, match="'target': expected a positive number or None"):
        musyn(thesis_mq, 1, 1, [[1, 1], [1, 1]], omega, target=-1.0)


def test_iteration_record_round_trip():
    it = DKIteration(index=2, gamma=1.0, scaled_norm=1.0, mu_peak=0.9, mu_peak_frequency=3.0, d_orders=(2, 2),
                     candidates=7, fit_peak=None, pointwise_peak=None, fit_errors=(), controller_order=14, seconds=0.1)
    assert DKIteration.from_dict(json.loads(json.dumps(it.to_dict()))) == it


def _discrete_thesis_mq(dt):
    """M_Q (5.8) of the ZOH plant (4.11) with the Tustin weights, from python-control's own c2d and
    interconnection (not robust.youla): inputs (w1, w2, u), outputs (z1 = W2 u,
    z2 = W1 (w2 - w1 - u), y = G (w2 - w1))."""
    import ilcdata

    G = control.ss(control.c2d(ilcdata.load_model("thesis-g2r"), dt, "zoh"))
    W1 = control.ss(control.c2d(ilcdata.load_model("thesis-w1"), dt, "tustin"))
    W2 = control.ss(control.c2d(ilcdata.load_model("thesis-w2"), dt, "tustin"))
    rows = [W2 * control.ss([], [], [], [[0.0, 0.0, 1.0]], dt), W1 * control.ss([], [], [], [[-1.0, 1.0, -1.0]], dt),
            G * control.ss([], [], [], [[-1.0, 1.0, 0.0]], dt)]
    shared = control.ss([], [], [], np.vstack([np.eye(3)] * 3), dt)   # the three rows see the same inputs
    return control.append(*rows) * shared


def test_a_discrete_plant_gets_a_discrete_controller_judged_on_the_unit_circle():
    dt = 0.004
    P = _discrete_thesis_mq(dt)
    omega = np.logspace(-3, np.log10(0.99 * np.pi / dt), 60)
    check = np.append(np.logspace(-3, np.log10(0.999 * np.pi / dt), 400), np.pi / dt)
    result = musyn(P, 1, 1, [[1, 1], [1, 1]], omega, omega_check=check, max_iterations=2)
    K = result.controller
    assert K.dt == dt and result.closed_loop.dt == dt
    # the closed loop with the plant itself is stable in z and its mu on the unit circle is the result's
    N = lft_lower(P, K)
    assert np.max(np.abs(np.linalg.eigvals(N.A))) < 1
    np.testing.assert_allclose(mussv(freqresp(N, check), [[1, 1], [1, 1]], check).upper, result.mu_upper_check,
                               rtol=1e-7)
    assert np.array_equal(result.omega, omega) and result.mu_peak_frequency in omega
    assert all(0 < it.mu_peak_frequency < np.pi / dt for it in result.history)
    # D = I first: ||N||_inf over the unit circle bounds mu at every frequency, Nyquist included
    assert result.scaled_norm >= result.mu_peak_check * (1 - 1e-9)
    # better than the continuous thesis controller's 0.6312 already after two iterations, and
    # above the bound |W2(0)| = 0.5 of every controller
    assert 0.5 < result.mu_peak_check < 0.62


@pytest.mark.parametrize("nmeas, ncon, message", [
    (0, 1, "'nmeas': expected the number of measurements .* from 1 to 2 .*got 0"),
    (1, 3, "'ncon': expected the number of controls .* from 1 to 2 .*got 3"),
    (1.0, 1, "'nmeas': .*got 1.0"),
])
def test_nmeas_and_ncon_are_checked_before_the_block_shapes(thesis_mq, nmeas, ncon, message):
    with pytest.raises(ConfigError, match=message):
        musyn(thesis_mq, nmeas, ncon, [[1, 1], [1, 1]], np.logspace(-3, 5, 50))


def test_a_discrete_grid_beyond_nyquist_is_refused():
    P = _discrete_thesis_mq(0.004)
    with pytest.raises(ConfigError, match="'omega': a discrete plant has frequencies below its Nyquist frequency "
                                          "785.398 rad/s; the grid ends at 1000"):
        musyn(P, 1, 1, [[1, 1], [1, 1]], np.logspace(-3, 3, 50))
