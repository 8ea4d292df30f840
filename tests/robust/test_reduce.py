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


def _with_integrators(rng, stable, pole=0.0):
    """stable + one integrator per output (pole at ``pole``: 0 or a hair off, as identified),
    mixed by a random similarity transform so the split has to find the integrators."""
    dt = stable.dt
    n, p = stable.nstates, stable.noutputs
    a = np.exp(pole * dt) if dt else pole       # the integrator's pole (z = 1 or s = 0 when pole = 0)
    A = scipy.linalg.block_diag(stable.A, a * np.eye(p))
    B = np.vstack([stable.B, rng.standard_normal((p, stable.ninputs))])
    C = np.hstack([stable.C, np.eye(p)])
    T = np.eye(n + p) + 0.3 * rng.standard_normal((n + p, n + p))
    return control.ss(np.linalg.solve(T, A @ T), np.linalg.solve(T, B), C @ T, stable.D, dt), \
        control.ss(a * np.eye(p), B[n:], np.eye(p), np.zeros_like(stable.D), dt)


@pytest.mark.parametrize("dt, pole", [(0, 0.0), (0, -1e-9), (0.01, 0.0), (0.01, -1e-9)])
def test_integrators_are_kept_and_the_rest_reduced_within_its_bound(dt, pole, random_stable):
    rng = np.random.default_rng(24)
    stable = random_stable(rng, 6, 2, 2, dt)
    G, integrators = _with_integrators(rng, stable, pole)
    r = balanced_reduction(G, 5, boundary="keep")
    assert (r.n_boundary, r.n_unstable, r.system.nstates) == (2, 0, 5)
    assert "2 poles on or within 1e-06 x max|p| of the stability boundary" in r.note
    # Kept exactly: the reduced model's slowest poles are the integrators' (relative to the
    # fastest pole, rounding of the similarity transform and of the Schur form).
    speeds = np.log(poles(r.system).astype(complex)) / dt if dt else poles(r.system)
    scale = np.abs(np.log(poles(G).astype(complex)) / dt if dt else poles(G)).max()
    np.testing.assert_allclose(np.sort(np.abs(speeds))[:2], abs(pole), atol=1e-10 * scale)
    # the Hankel singular values and the bound are those of the stable part (realization-independent)
    np.testing.assert_allclose(r.hsv, hankel_singular_values(stable), rtol=1e-6)
    assert r.bound == pytest.approx(2 * r.hsv[3:].sum(), rel=1e-12)
    assert r.error <= r.bound and r.dc_error < 1e-9       # SPA of the reduced part matches its DC
    # G - Gr within the bound over the band where G is finite (away from the integrators' s = 0)
    w = np.logspace(-2, np.log10(np.pi / dt) if dt else 3, 300)
    assert np.linalg.norm(freqresp(G, w) - freqresp(r.system, w), 2, axis=(1, 2)).max() <= r.bound * (1 + 1e-6)
    # Below the other poles G is the integrators' 1/s: reproduced to 1e-5 relative (the split's
    # rounding, amplified by 1/|s| and cond(T) of the random mixing; 1e-7 measured), within the bound.
    low = np.logspace(-6, -4, 5)
    error = np.linalg.norm(freqresp(G, low) - freqresp(r.system, low), 2, axis=(1, 2))
    assert error.max() <= r.bound
    assert np.max(error / np.linalg.norm(freqresp(G, low), 2, axis=(1, 2))) < 1e-5
    assert ReductionResult.from_dict(r.to_dict()).n_boundary == 2
    assert np.isinf(hankel_singular_values(G, boundary="keep")[:2]).all()
    with pytest.raises(ConfigError, match=r"below the 2 poles kept \(2 on or near the stability boundary"):
        balanced_reduction(G, 1, boundary="keep")


def test_a_near_integrator_of_a_companion_form_is_kept():
    # As identified (issue 14): the integrator lands at -6e-8 rad/s beside a pole at 700 rad/s,
    # a relative 1e-10, inside AXIS_RTOL; the refusal message for the arm plant is tested in
    # tests/ilccli/test_reduce_command.py, where the default mode breaks down.
    den = np.polymul(np.polymul([1.0, 6e-8], [1.0, 0.08]), np.polymul([1.0, 0.7], [1.0, 700.0]))
    G = control.ss(control.tf([50.0, 100.0], den))
    r = balanced_reduction(G, 2, boundary="keep")
    assert (r.n_boundary, r.n_unstable) == (1, 0) and r.error <= r.bound
    assert np.sort(np.abs(poles(r.system)))[0] == pytest.approx(6e-8, rel=1e-3)   # its pole, unmoved
    w = np.logspace(-2, 4, 300)
    assert np.linalg.norm(freqresp(G, w) - freqresp(r.system, w), 2, axis=(1, 2)).max() <= r.bound * (1 + 1e-6)


def test_boundary_choice_is_checked():
    with pytest.raises(ConfigError, match="'boundary': unknown 'drop'"):
        balanced_reduction(ilcdata.load_model("thesis-g2"), 3, boundary="drop")
    with pytest.raises(ModelError, match=r"boundary='keep'"):
        balanced_reduction(control.tf([1.0], [1.0, 1.0, 0.0]), 1)


def test_keep_does_not_change_a_system_without_boundary_poles():
    G = ilcdata.load_model("thesis-g2")
    a, b = balanced_reduction(G, 3), balanced_reduction(G, 3, boundary="keep")
    assert b.n_boundary == 0
    np.testing.assert_array_equal(a.system.A, b.system.A)
    assert (a.bound, a.error, a.note) == (b.bound, b.error, b.note)
    assert ReductionResult.from_dict(b.to_dict()).n_boundary == 0
