import json
import warnings

import control
import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg

from ilcbase.errors import AssumptionError, ConfigError, DesignError, ModelError
from ilcbase.lti import freqresp
from robust.hinf import (HinfResult, check_hinf_assumptions, hinf_norm, hinf_synthesis, hinfsyn,
                         riccati_infeasibility)
from robust.lft import lft_lower


def lmi_optimal_gamma(P, nmeas, ncon):
    """Optimal H-infinity level from the LMI characterization of Gahinet & Apkarian (1994),
    thm. 4.3: an independent route to the same number (no Riccati equations, no SB10AD)."""
    nz, nw = P.noutputs - nmeas, P.ninputs - ncon
    A, B1, B2 = P.A, P.B[:, :nw], P.B[:, nw:]
    C1, C2 = P.C[:nz], P.C[nz:]
    D11, D12, D21 = P.D[:nz, :nw], P.D[:nz, nw:], P.D[nz:, :nw]
    n = A.shape[0]
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    g = cp.Variable()
    NR = scipy.linalg.null_space(np.hstack([B2.T, D12.T]))
    NS = scipy.linalg.null_space(np.hstack([C2, D21]))
    TR = scipy.linalg.block_diag(NR, np.eye(nw))
    TS = scipy.linalg.block_diag(NS, np.eye(nz))
    MR = cp.bmat([[A @ R + R @ A.T, R @ C1.T, B1],
                  [C1 @ R, -g * np.eye(nz), D11],
                  [B1.T, D11.T, -g * np.eye(nw)]])
    MS = cp.bmat([[A.T @ S + S @ A, S @ B1, C1.T],
                  [B1.T @ S, -g * np.eye(nw), D11.T],
                  [C1, D11, -g * np.eye(nz)]])
    eps = 1e-9
    cons = [TR.T @ MR @ TR << -eps * np.eye(TR.shape[1]),
            TS.T @ MS @ TS << -eps * np.eye(TS.shape[1]),
            cp.bmat([[R, np.eye(n)], [np.eye(n), S]]) >> 0]
    cp.Problem(cp.Minimize(g), cons).solve(solver="CLARABEL", tol_gap_abs=1e-9, tol_gap_rel=1e-9, tol_feas=1e-9)
    return float(g.value)


def scherer_example():
    """Scherer, Gahinet & Chilali (1997), Example 7 (p. 907): the plant as printed there."""
    A = np.array([[0, 10, 2], [-1, 1, 0], [0, 2, -5]], float)
    B = np.array([[1, 0], [0, 1], [1, 0]], float)
    C = np.array([[1, 0, 0], [0, 0, 0], [0, 1, 0]], float)
    D = np.array([[0, 0], [0, 1], [2, 0]], float)
    return control.ss(A, B, C, D)


def test_gamma_matches_an_independent_lmi_solution():
    P = scherer_example()
    res = hinf_synthesis(P, 1, 1, rtol=1e-6)
    reference = lmi_optimal_gamma(P, 1, 1)
    # Interior-point LMI solutions are feasible points, accurate to a few 1e-6 relative on
    # this plant (measured 3e-6); the bisection brackets the optimum to rtol = 1e-6.
    assert res.gamma_lower <= reference
    assert res.gamma == pytest.approx(reference, rel=1e-5)


def test_thesis_mq_reaches_the_dc_bound_and_closed_loop_is_verified(thesis_mq):
    # At s = 0, M1 = [W2 T; W1 S][-1, 1] with W1 = 1, W2 = 0.5, S + T = 1, so every Q gives
    # sigma(M1(0)) >= min_T sqrt(2 (T^2/4 + (1 - T)^2)) = sqrt(0.4); the optimum attains it.
    res = hinfsyn(thesis_mq, 1, 1, rtol=1e-6)
    assert res.gamma_lower <= np.sqrt(0.4) * (1 + 1e-12) and res.gamma / res.gamma_lower - 1 <= 1e-6
    assert res.gamma == pytest.approx(np.sqrt(0.4), rel=1e-6)
    assert res.achieved_norm <= res.gamma * (1 + res.rtol / 10)
    assert res.stability_margin > 0
    assert np.all(np.linalg.eigvals(res.closed_loop.A).real < 0)
    # The closed loop stored is F_l(P, K): compare with the LFT evaluated pointwise.
    w = np.logspace(-2, 4, 50)
    Pw, Kw = freqresp(thesis_mq, w), freqresp(res.controller, w)[:, 0, 0]
    lft = Pw[:, :2, :2] + Pw[:, :2, 2:] * (Kw / (1 - Pw[:, 2, 2] * Kw))[:, None, None] * Pw[:, 2:, :2]
    np.testing.assert_allclose(freqresp(res.closed_loop, w), lft, rtol=1e-8, atol=1e-12)
    assert np.max(np.linalg.svd(lft, compute_uv=False)) <= res.achieved_norm * (1 + 1e-9)


def test_a_poor_bracket_is_widened_not_trusted(thesis_mq):
    tight = hinf_synthesis(thesis_mq, 1, 1, rtol=1e-3)
    low_guess = hinf_synthesis(thesis_mq, 1, 1, gamma_range=(0.01, 0.02), rtol=1e-3)
    high_guess = hinf_synthesis(thesis_mq, 1, 1, gamma_range=(50.0, 100.0), rtol=1e-3)
    for res in (low_guess, high_guess):
        assert res.gamma_lower <= tight.gamma and res.gamma >= tight.gamma_lower
        assert res.gamma == pytest.approx(tight.gamma, rel=2e-3)


def test_hinf_norm_of_a_resonance():
    # |1/(s^2 + 2 z w s + w^2)| peaks at w sqrt(1 - 2 z^2) with value 1/(2 z sqrt(1 - z^2)) / w^2
    z, wn = 0.05, 10.0
    g, f = hinf_norm(control.tf([1], [1, 2 * z * wn, wn**2]))
    assert g == pytest.approx(1 / (2 * z * np.sqrt(1 - z**2)) / wn**2, rel=1e-9)
    assert f == pytest.approx(wn * np.sqrt(1 - 2 * z**2), rel=1e-6)


def test_result_round_trips_through_json(thesis_mq):
    res = hinf_synthesis(thesis_mq, 1, 1)
    back = HinfResult.from_dict(json.loads(json.dumps(res.to_dict())))
    assert back.gamma == res.gamma and back.rcond == res.rcond and back.evaluations == res.evaluations
    for a, b in ((back.controller, res.controller), (back.closed_loop, res.closed_loop)):
        for m in "ABCD":
            np.testing.assert_array_equal(getattr(a, m), getattr(b, m))


def _mixed_sensitivity(wp, wu, g):
    """P for min ||[Wp S; Wu K S]||: inputs [r, u], outputs [Wp e, Wu u, e], e = r - G u."""
    return control.ss(control.tf(
        [[wp.num[0][0], (-wp * g).num[0][0]], [[0], wu.num[0][0]], [[1], (-g).num[0][0]]],
        [[wp.den[0][0], (-wp * g).den[0][0]], [[1], wu.den[0][0]], [[1], (-g).den[0][0]]],
    ))


def test_missing_control_weight_violates_a2():
    g = control.tf([1], [1, 1])
    P = _mixed_sensitivity(control.tf([1], [1, 0.1]), control.tf([1], [0.1, 1]), g)
    with pytest.raises(AssumptionError, match="A2: D12.*nonzero penalty.*small weight on the control"):
        hinf_synthesis(P, 1, 1)


def test_noise_free_measurement_violates_a2():
    # y = G u + G d: no direct noise on the measurement
    g = control.tf([1], [1, 1])
    P = control.ss(control.tf([[(g).num[0][0], g.num[0][0]], [[0], [0.1]], [g.num[0][0], g.num[0][0]]],
                              [[g.den[0][0], g.den[0][0]], [[1], [1]], [g.den[0][0], g.den[0][0]]]))
    with pytest.raises(AssumptionError, match="A2: D21.*full row rank.*sensor-noise weight"):
        hinf_synthesis(P, 1, 1)


def test_integrator_in_a_performance_weight_violates_a1():
    g = control.tf([1], [1, 1])
    P = _mixed_sensitivity(control.tf([1], [1, 0]), control.tf([0.1], [1]), g)
    with pytest.raises(AssumptionError, match=r"A1 \(detectability.*s = 0.*s \+ 1e-4"):
        check_hinf_assumptions(P, 1, 1)


def test_zero_on_the_imaginary_axis_violates_a3():
    # The plant and the control weight both have a zero at s = j: P12 = [Wu; -Wp G] loses rank there.
    g = control.tf([1, 0, 1], [1, 2, 1])
    P = _mixed_sensitivity(control.tf([1], [1, 0.1]), control.tf([0.1, 0, 0.1], [1, 2, 1]), g)
    with pytest.raises(AssumptionError, match=r"A3: P12.*imaginary axis.*at 1 rad/s"):
        hinf_synthesis(P, 1, 1)


def test_bad_arguments():
    P = scherer_example()
    with pytest.raises(ModelError, match="'P': expected a continuous-time"):
        hinf_synthesis(control.ss(P.A, P.B, P.C, P.D, 0.1), 1, 1)
    with pytest.raises(ModelError, match="nmeas=3 and ncon=1 must leave"):
        hinf_synthesis(P, 3, 1)
    with pytest.raises(ConfigError, match="'ncon': expected a positive integer, got 0"):
        hinf_synthesis(P, 1, 0)
    with pytest.raises(ConfigError, match="'rtol': expected a relative tolerance in \\(0, 1\\), got 0"):
        hinf_synthesis(P, 1, 1, rtol=0)
    with pytest.raises(ConfigError, match="'gamma_range': expected finite 0 <= low < high"):
        hinf_synthesis(P, 1, 1, gamma_range=(3.0, 1.0))


def test_unreachable_gamma_raises_instead_of_returning_inf():
    with pytest.raises(DesignError, match="no stabilizing controller achieves .* <= 5"):
        hinf_synthesis(scherer_example(), 1, 1, gamma_range=(1.0, 2.0), gamma_max=5.0)


def _random_plant(rng, n, nw, ncon, nz, nmeas, d22=False):
    """A stable random generalized plant; D12, D21 have full rank almost surely."""
    A = rng.standard_normal((n, n))
    A -= (np.linalg.eigvals(A).real.max() + 0.2 + rng.random()) * np.eye(n)
    B, C = rng.standard_normal((n, nw + ncon)), rng.standard_normal((nz + nmeas, n))
    D = rng.standard_normal((nz + nmeas, nw + ncon))
    if not d22:
        D[nz:, nw:] = 0.0
    return control.ss(A, B, C, D)


# (nw, ncon, nz, nmeas) for which SB10AD's D11 floor is read from a workspace slot the second
# DGESVD call overwrites (with its optimal workspace size, 67 or 201 on OpenBLAS): SB10AD
# then refuses every gamma below that number with info = 6 (issue 12).
SB10AD_FLOOR_SIZES = [(3, 1, 2, 2), (2, 1, 3, 1), (5, 1, 4, 2)]


@pytest.mark.parametrize("sizes", SB10AD_FLOOR_SIZES)
def test_sb10ad_floor_is_not_taken_as_proof(sizes):
    # A 1-state plant of the kind; before the fix every such plant gave gamma ~ 67
    # (or ~ 201) with a "lower bound" just below it, whatever its optimum.
    nw, ncon, nz, nmeas = sizes
    P = _random_plant(np.random.default_rng(3), 1, nw, ncon, nz, nmeas)
    res = hinfsyn(P, nmeas, ncon)
    reference = lmi_optimal_gamma(P, nmeas, ncon)
    # The LMI optimum is a feasible point accurate to ~1e-6 relative (interior point, tol 1e-9);
    # the bisection brackets the optimum to rtol = 1e-3.
    assert res.gamma_lower <= reference * (1 + 1e-6)
    assert res.gamma <= reference * (1 + 1e-3)
    assert res.achieved_norm <= res.gamma * (1 + res.rtol / 10)
    # the lower bound is one the toolkit refutes itself; the level returned is not refuted
    assert riccati_infeasibility(P, nmeas, ncon, res.gamma_lower)
    assert riccati_infeasibility(P, nmeas, ncon, res.gamma) is None


def test_riccati_conditions_refute_below_the_optimum_and_not_above():
    P = scherer_example()
    optimum = lmi_optimal_gamma(P, 1, 1)
    assert riccati_infeasibility(P, 1, 1, optimum * (1 - 1e-4)) is not None
    assert riccati_infeasibility(P, 1, 1, optimum * (1 + 1e-4)) is None
    assert "D11 (Parrott) bound" in riccati_infeasibility(P, 1, 1, 0.0)


def test_fifty_random_plants_against_python_control():
    # control.hinfsyn (SB10AD job 3: bisection, then a scan down in steps of 0.1) reports the
    # last level whose loop was stable, which can be far below what its controller achieves
    # (SB10RD does not check rho(X Y) < gamma^2); so we compare with the H-infinity norm its
    # controller actually achieves: ours <= theirs * 1.001 (our bisection rtol is 1e-3), and our
    # proved lower bound can never exceed a norm some controller achieves. About 10 s of CPU,
    # two thirds of it python-control's (its bisection starts at 1e100 and its scan steps by
    # 0.1): the acceptance asks for 50 plants.
    rng = np.random.default_rng(1200)
    compared = 0
    for _ in range(50):
        ncon, nmeas = (int(k) for k in rng.integers(1, 3, size=2))
        sizes = (nmeas + int(rng.integers(0, 3)), ncon, ncon + int(rng.integers(0, 3)), nmeas)
        P = _random_plant(rng, int(rng.integers(1, 5)), *sizes, d22=bool(rng.random() < 0.5))
        ours = hinfsyn(P, nmeas, ncon)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            K, _, _, _ = control.hinfsyn(P, nmeas, ncon)
        N = lft_lower(P, K)
        if np.max(np.linalg.eigvals(N.A).real) >= 0:
            continue
        theirs = hinf_norm(N)[0]
        assert ours.gamma <= theirs * 1.001
        assert ours.gamma_lower <= theirs * (1 + 1e-9)
        compared += 1
    assert compared >= 45


def test_result_unpacks_like_python_control(thesis_mq):
    res = hinfsyn(thesis_mq, 1, 1)
    K, CL, gam, rcond = res
    assert K is res.controller and CL is res.closed_loop and gam == res.gamma and rcond == res.rcond



def test_a_badly_scaled_realization_passes_the_assumptions_and_reaches_the_same_gamma():
    P = scherer_example()
    S = np.diag([1e-4, 1.0, 1e4])   # a state similarity: the same plant
    Pb = control.ss(np.linalg.solve(S, P.A @ S), np.linalg.solve(S, P.B), P.C @ S, P.D)
    check_hinf_assumptions(Pb, 1, 1)   # the PBH test on the raw realization took a mode for uncontrollable
    # both bisections bracket the same optimum to rtol 1e-6
    assert hinf_synthesis(Pb, 1, 1, rtol=1e-6).gamma == pytest.approx(hinf_synthesis(P, 1, 1, rtol=1e-6).gamma, rel=2e-6)
