"""Fit (4.3) and compare with MATLAB semantics (simulation from the input; initial state estimated or zero)."""

import control
import numpy as np
import pytest
import scipy.signal

from ilcbase.errors import DataError, ModelError
from sysid.fit import Comparison, compare, fit_percent, simulate
from sysid.record import Record


def test_fit_is_equation_4_3():
    y = np.array([1.0, 2.0, 4.0, 3.0])
    yhat = np.array([1.5, 2.0, 3.0, 3.0])
    expected = (1 - np.sqrt(0.25 + 1.0) / np.linalg.norm(y - 2.5)) * 100
    assert fit_percent(y, yhat) == pytest.approx(expected, rel=1e-14)
    assert fit_percent(y, y) == 100.0
    assert fit_percent(y, np.full(4, 2.5)) == pytest.approx(0.0, abs=1e-12)


def test_fit_errors():
    with pytest.raises(DataError, match=r"fit: 'y' has shape \(3,\), 'yhat' \(2,\); expected equal 1-D shapes"):
        fit_percent([1, 2, 3], [1, 2])
    with pytest.raises(DataError, match=r"the measured output is constant, so \(4.3\) divides by zero"):
        fit_percent([1, 1, 1], [1, 2, 3])
    with pytest.raises(DataError, match=r"non-finite samples; expected finite samples"):
        fit_percent([1, 2, 3], [1, np.inf, 3])


def _record(model, n=400):
    rng = np.random.default_rng(8)
    r = np.repeat(rng.choice([-15.0, 15.0], n // 40), 40)
    y = simulate(model, r)
    return Record(t=np.arange(n) * 0.004, r=r, u=np.zeros(n), y=y, dt=0.004, name="val.csv")


def test_compare_simulates_from_the_input_not_one_step_ahead():
    T = control.tf([0.0, 0.05, 0.03], [1.0, -1.2, 0.4], 0.004)
    rec = _record(T)
    assert compare(T, rec).fit == pytest.approx(100.0, abs=1e-9)
    # a model with the right one-step structure but another gain is penalised over the whole run
    wrong = control.tf([0.0, 0.05, 0.03 * 1.1], [1.0, -1.2, 0.4], 0.004)
    result = compare(wrong, rec, initial="zero")
    expected = fit_percent(rec.y, scipy.signal.lfilter([0.0, 0.05, 0.033], [1.0, -1.2, 0.4], rec.r))
    assert result.fit == pytest.approx(expected, rel=1e-12)
    y, r = rec.y, rec.r
    one_step = np.r_[y[:2], 1.2 * y[1:-1] - 0.4 * y[:-2] + 0.05 * r[1:-1] + 0.033 * r[:-2]]
    assert result.fit < fit_percent(y, one_step) - 2  # prediction would hide the gain error
    assert result.input == "r" and result.record == "val.csv"


def test_simulate_state_space_equals_transfer_function():
    T = control.tf([0.0, 0.05, 0.03], [1.0, -1.2, 0.4], 0.004)
    u = np.random.default_rng(0).standard_normal(300)
    np.testing.assert_allclose(simulate(control.ss(T), u), simulate(T, u), rtol=1e-10, atol=1e-12)


def test_compare_checks_the_sample_time():
    T = control.tf([0.05], [1.0, -0.9], 0.01)
    with pytest.raises(ModelError, match=r"'model': sample time 0.01 s; expected the record's dt = 0.004 s"):
        compare(T, _record(control.tf([0.05], [1.0, -0.9], 0.004)))
    with pytest.raises(ModelError, match=r"'model': continuous; expected a discrete system"):
        simulate(control.tf([1], [1, 1]), np.ones(3))


def test_comparison_round_trip():
    T = control.tf([0.0, 0.05], [1.0, -0.9], 0.004)
    result = compare(T, _record(T))
    back = Comparison.from_dict(result.to_dict())
    assert back.to_dict() == result.to_dict()


def test_compare_input_column():
    T = control.tf([0.05], [1.0, -0.9], 0.004)
    with pytest.raises(DataError, match=r"compare: input 'x'; expected 'r' \(closed loop\) or 'u' \(plant\)"):
        compare(T, _record(T), input="x")


def test_compare_estimates_the_initial_state_as_matlab_does():
    T = control.tf([0.0, 0.05, 0.03], [1.0, -1.2, 0.4], 0.004)
    rec = _record(T)
    # the same record, but it starts from a state away from rest: the free response is added
    x0 = np.array([3.0, -2.0])
    ss = control.ss(T)
    free = np.array([(np.asarray(ss.C) @ np.linalg.matrix_power(np.asarray(ss.A), k) @ x0).item()
                     for k in range(rec.n)])
    moved = Record(rec.t, rec.r, rec.u, rec.y + free, rec.dt, name="moved.csv")
    estimated = compare(ss, moved)   # x0 in the coordinates of the state-space model given
    assert estimated.initial == "estimate"
    # the output is linear in x0, so least squares recovers it exactly (noise-free data)
    assert estimated.fit == pytest.approx(100.0, abs=1e-7)
    np.testing.assert_allclose(estimated.x0, x0, rtol=1e-8)
    from_rest = compare(ss, moved, initial="zero")   # from rest, the start is missed
    assert from_rest.fit == pytest.approx(fit_percent(moved.y, simulate(T, moved.r)), rel=1e-12)
    assert from_rest.fit < 99.9
    # fitted on the first 50 samples only, the same x0 (it is identifiable from a few samples)
    np.testing.assert_allclose(compare(ss, moved, window=50).x0, x0, rtol=1e-8)
    # a transfer function's own state (observable canonical form) gives the same fit
    assert compare(T, moved).fit == pytest.approx(100.0, abs=1e-7)
    back = Comparison.from_dict(estimated.to_dict())
    assert back.to_dict() == estimated.to_dict()


def test_compare_option_errors():
    T = control.tf([0.05], [1.0, -0.9], 0.004)
    rec = _record(T)
    with pytest.raises(DataError, match=r"compare: initial 'e'; expected 'estimate' or 'zero'"):
        compare(T, rec, initial="e")
    with pytest.raises(DataError, match=r"compare: window 0; expected a number of samples in 1..400"):
        compare(T, rec, window=0)


def test_state_space_simulation_matches_stepping_the_recursion():
    # the doubling Krylov + FFT convolution must give what x(k+1) = A x + B u gives, also for a
    # slow pole near z = 1 (a loop slow against its sample rate)
    rng = np.random.default_rng(3)
    sys = control.ss(control.tf([0.0, 2e-4, -1.9e-4], np.poly([0.999, 0.9, 0.5]), 0.004))
    u = rng.standard_normal(3000)
    A, B, C, D = (np.asarray(M) for M in (sys.A, sys.B, sys.C, sys.D))
    x, stepped = np.zeros(A.shape[0]), np.empty(u.size)
    for k, uk in enumerate(u):
        stepped[k] = (C @ x).item() + D.item() * uk
        x = A @ x + B[:, 0] * uk
    # relative to the output's size: FFT convolution rounds at eps * sum|h| |u|
    np.testing.assert_allclose(simulate(sys, u), stepped, rtol=0, atol=1e-10 * np.max(np.abs(stepped)))
