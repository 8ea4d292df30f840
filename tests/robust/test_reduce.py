import control
import numpy as np
import pytest
import scipy.linalg

import ilcdata
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import freqresp, poles
from robust.reduce import ReductionResult, balanced_reduction, balred, hankel_singular_values

THESIS_BAND = np.logspace(-2, 3, 1000)  # 0.01-1000 rad/s, the band of the acceptance


def _max_relative(a, b, w):
    return float(np.max(np.abs(freqresp(a, w) / freqresp(b, w) - 1)))


def _pole_error(a, b):
    pa, pb = np.sort_complex(poles(a)), np.sort_complex(poles(b))
    return float(np.max(np.abs(pa - pb) / np.abs(pb)))


@pytest.mark.parametrize("full, printed", [("thesis-g1", "thesis-g1r"), ("thesis-g2", "thesis-g2r")])
def test_bspa_of_thesis_plants_reproduces_4_10_and_4_11(full, printed):
    # Thesis eqs. (4.4)/(4.5) -> (4.10)/(4.11). The thesis prints 4 digits, so responses and
    # poles are compared (issue acceptance: 1 %), not single small coefficients.
    G, Gr_thesis = ilcdata.load_model(full), ilcdata.load_model(printed)
    r = balanced_reduction(G, 3, "spa")
    assert r.order == 3 and r.system.nstates == 3
    assert _max_relative(r.system, Gr_thesis, THESIS_BAND) < 0.01
    assert _pole_error(r.system, Gr_thesis) < 0.01
    assert r.dc_error < 1e-9                             # SPA matches DC (4.9)
    assert r.dc_full[0, 0] == pytest.approx(G.dcgain(), rel=1e-12)
    assert r.error <= r.bound                            # 2 * sum of discarded sigma_i
    # Balanced truncation of the same plant misses by far more and does not preserve DC.
    t = balanced_reduction(G, 3, "truncate")
    assert _max_relative(t.system, Gr_thesis, THESIS_BAND) > 0.5
    assert _pole_error(t.system, Gr_thesis) > 0.3
    assert t.dc_error > 1e-5
    assert t.error <= t.bound


def test_hankel_singular_values_are_realization_independent():
    G = ilcdata.load_model("thesis-g1")
    hsv = hankel_singular_values(G)
    assert hsv.shape == (9,) and np.all(np.diff(hsv) <= 0)
    ss = control.ss(G)
    rng = np.random.default_rng(21)
    T = np.eye(9) + 0.1 * rng.standard_normal((9, 9))
    similar = control.ss(np.linalg.solve(T, ss.A @ T), np.linalg.solve(T, ss.B), ss.C @ T, ss.D)
    np.testing.assert_allclose(hankel_singular_values(similar), hsv, rtol=1e-6)
    # sigma_1 <= ||G||_inf <= 2 sum sigma_i
    peak = np.abs(freqresp(G, np.logspace(-4, 4, 4000))).max()
    assert hsv[0] <= peak <= 2 * hsv.sum()


def test_truncation_is_balanced(random_stable):
    sys = random_stable(np.random.default_rng(22), 6, 2, 2)
    r = balanced_reduction(sys, 3, "truncate")
    A, B, C = r.system.A, r.system.B, r.system.C
    Wc = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
    np.testing.assert_allclose(Wc, np.diag(r.hsv[:3]), atol=1e-8 * r.hsv[0])
    np.testing.assert_allclose(Wo, np.diag(r.hsv[:3]), atol=1e-8 * r.hsv[0])


@pytest.mark.parametrize("dt", [0, 0.01])
def test_mimo_continuous_and_discrete(dt, random_stable):
    sys = random_stable(np.random.default_rng(23), 8, 2, 3, dt)
    for method in ("spa", "truncate"):
        r = balanced_reduction(sys, 4, method)
        assert r.system.nstates == 4 and r.system.dt == sys.dt
        assert np.all(np.abs(poles(r.system)) < 1) if dt else np.all(poles(r.system).real < 0)
        assert r.error <= r.bound
        assert r.bound == pytest.approx(2 * r.hsv[4:].sum(), rel=1e-12)
    assert balanced_reduction(sys, 4, "spa").dc_error < 1e-9     # at z = 1 for the discrete case


def test_unstable_part_is_kept_and_said():
    stable = control.tf([2.0, 3.0], [1.0, 4.0, 5.0, 2.0, 0.3])
    G = stable + control.tf([1.0], [1.0, -1.0]) + control.tf([0.5], [1.0, -2.0])
    r = balanced_reduction(G, 4)
    assert r.n_unstable == 2 and "2 unstable poles, kept unchanged" in r.note
    unstable = np.sort(poles(r.system).real)[-2:]
    np.testing.assert_allclose(unstable, [1.0, 2.0], rtol=1e-10)
    np.testing.assert_allclose(r.hsv, hankel_singular_values(stable), rtol=1e-8)
    assert r.error <= r.bound
    hsv = hankel_singular_values(G)
    assert np.isinf(hsv[:2]).all() and np.isfinite(hsv[2:]).all()
    with pytest.raises(ConfigError, match="below the 2 unstable poles"):
        balanced_reduction(G, 1)


@pytest.mark.parametrize(
    "sys, message",
    [
        (control.tf([1.0], [1.0, 1.0, 0.0]), r"poles \[0.0\] on the imaginary axis.*shift the axis: reduce G\(s \+ a\)"),
        (control.tf([1.0], [1.0, 0.0, 4.0]), r"on the imaginary axis"),
        (control.tf([1.0], [1.0, -1.0], 0.1), r"on the unit circle.*G\(rho z\)"),
    ],
)
def test_boundary_poles_are_refused_with_a_suggestion(sys, message):
    with pytest.raises(ModelError, match=message):
        balanced_reduction(sys, 1)
    with pytest.raises(ModelError, match=message):
        hankel_singular_values(sys)


def test_bad_orders_and_methods():
    G = ilcdata.load_model("thesis-g2")
    for order in (-1, 6, 2.5, True):
        with pytest.raises(ConfigError, match="'order' must be an integer from 0 to 5"):
            balanced_reduction(G, order)
    with pytest.raises(ConfigError, match="unknown 'bspa'"):
        balanced_reduction(G, 3, "bspa")
    with pytest.raises(ModelError, match="no states"):
        balanced_reduction(control.tf([2.0], [1.0]), 0)


def test_equal_singular_values_warn_and_full_order_is_exact():
    twin = control.ss(-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2)))   # sigma = 0.5, 0.5
    with pytest.warns(RuntimeWarning, match="splits equal Hankel singular values"):
        balanced_reduction(twin, 1)
    r = balanced_reduction(ilcdata.load_model("thesis-g2"), 5)
    assert r.bound == 0.0 and r.error < 1e-9 * np.abs(freqresp(r.full, r.omega)).max()


def test_alias_and_round_trip():
    assert balred is balanced_reduction
    r = balred(ilcdata.load_model("thesis-g2"), 3)
    back = ReductionResult.from_dict(r.to_dict())
    np.testing.assert_array_equal(back.system.A, r.system.A)
    np.testing.assert_array_equal(back.hsv, r.hsv)
    assert (back.bound, back.error, back.note, back.method) == (r.bound, r.error, r.note, r.method)


def test_matchdc_is_matlab_name_of_spa():
    G = ilcdata.load_model("thesis-g2")
    a, b = balred(G, 3, "matchdc"), balred(G, 3, "spa")
    assert a.method == "spa"
    np.testing.assert_array_equal(a.system.A, b.system.A)
    np.testing.assert_array_equal(a.system.D, b.system.D)


@pytest.mark.parametrize("omega, message", [
    ([], "non-empty 1-D array"),
    ([1.0, np.nan], "entry 1 is nan"),
    ([0.1, np.inf], "entry 1 is inf"),
    ([-1.0, 1.0], "entry 0 is -1.0"),
    (np.ones((3, 2)), r"shape \(3, 2\)"),
])
def test_a_bad_error_grid_is_refused(omega, message):
    with pytest.raises(ConfigError, match=f"'omega': .*{message}"):
        balred(ilcdata.load_model("thesis-g2"), 3, omega=omega)
