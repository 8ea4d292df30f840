import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ModelError
from robust.performance import RobustPerformance, robust_performance

GN = ilcdata.load_model("thesis-g2r")
C = ilcdata.load_model("thesis-controller")
W1, W2 = ilcdata.load_model("thesis-w1"), ilcdata.load_model("thesis-w2")
FILTER = ilcdata.load_model("thesis-filter")
GRID = np.logspace(-3, 5, 3000)  # the grid of the lead's check (thesis-numbers.md)


def test_thesis_controller_robust_performance_peak():
    # Thesis sec. 5.5 / fig. 5.18: || |W1 S| + |W2 T| ||_inf = 0.6312 (printed to 4 digits,
    # issue tolerance +-0.0005), near 8.1 rad/s; mu of M1 must agree (rank-one M1).
    r = robust_performance(C, GN, W1, W2, GRID)
    assert r.peak == pytest.approx(0.6312, abs=5e-4)
    assert r.mu_peak == pytest.approx(0.6312, abs=5e-4)
    assert r.peak_frequency == pytest.approx(8.1, abs=0.1)
    assert r.agreement < 1e-9
    assert r.holds and r.violations == []
    # the refined peak is the maximum of the curve, not below the grid's
    assert r.direct.max() <= r.peak <= r.direct.max() * (1 + 1e-4)
    # At low frequency the curve is |S(0)| + 0.5 |T(0)| from the DC gains, above the hard
    # floor 0.5 (W1(0) = 1, W2(0) = 0.5 and S + T = 1; thesis-numbers.md).
    L0 = C.dcgain() * GN.dcgain()
    assert r.direct[0] == pytest.approx(1 / (1 + L0) + 0.5 * L0 / (1 + L0), rel=1e-4)
    assert r.direct[0] >= 0.5


def test_thesis_controller_with_the_10_rad_s_filter_violates_between_14_and_22():
    # Thesis sec. 5.6 / fig. 5.19: 1.0781 (issue tolerance +-0.001), violated from about 14 to
    # about 22 rad/s; peak near 17.7 rad/s.
    r = robust_performance(C, GN, W1, W2, GRID, filter=FILTER)
    assert r.peak == pytest.approx(1.0781, abs=1e-3)
    assert r.mu_peak == pytest.approx(1.0781, abs=1e-3)
    assert r.peak_frequency == pytest.approx(17.7, abs=0.3)
    assert not r.holds and r.filtered
    assert len(r.violations) == 1
    low, high = r.violations[0]
    assert low == pytest.approx(14.0, abs=0.5) and high == pytest.approx(22.0, abs=0.5)
    # the edges are where the curve crosses 1
    inside = (r.omega > low) & (r.omega < high)
    assert np.all(r.direct[inside] > 1.0) and np.all(r.direct[~inside] <= 1.0)


def test_mu_and_direct_formula_agree_pointwise():
    r = robust_performance(C, GN, W1, W2, np.logspace(-2, 3, 200), filter=FILTER)
    np.testing.assert_allclose(r.mu.upper, r.direct, rtol=1e-10)
    np.testing.assert_allclose(r.mu.lower, r.direct, rtol=1e-10)
    np.testing.assert_allclose(r.nominal + r.stability, r.direct, rtol=1e-14)


def test_round_trip():
    r = robust_performance(C, GN, W1, W2, np.logspace(0, 2, 30), filter=FILTER)
    back = RobustPerformance.from_dict(r.to_dict())
    np.testing.assert_array_equal(back.direct, r.direct)
    np.testing.assert_array_equal(back.mu.upper, r.mu.upper)
    assert (back.peak, back.peak_frequency, back.violations) == (r.peak, r.peak_frequency, r.violations)


def test_bad_input():
    grid = np.logspace(-1, 2, 20)
    with pytest.raises(ModelError, match=r"C does not stabilize the plant: the loop C G has closed-loop poles"):
        robust_performance(control.tf([-1.0], [1.0]), GN, W1, W2, grid)
    with pytest.raises(ModelError, match="W1 is improper"):
        robust_performance(C, GN, control.tf([1.0, 1.0], [1.0]), W2, grid)
    with pytest.raises(ModelError, match="W2 has poles"):
        robust_performance(C, GN, W1, control.tf([1.0], [1.0, -1.0]), grid)
    with pytest.raises(ModelError, match="'omega': expected at least 3 increasing"):
        robust_performance(C, GN, W1, W2, [1.0, np.nan, 3.0])
    with pytest.raises(ModelError, match="sample time"):
        robust_performance(C, control.tf([1.0], [1.0, -0.5], 0.01), W1, W2, grid)


def test_the_peak_alone_is_the_full_analysis_peak():
    # same checks and the same refinement on the same grid: the same numbers, bit for bit
    from robust.performance import robust_performance_peak

    Gn = control.tf([2.0], [0.05, 1.0, 0.0])
    C = control.tf([0.8, 1.0], [0.01, 1.0])
    W1, W2 = control.tf([1.0], [0.09, 1.0]), control.tf([0.01, 0.5], [0.005, 1.0])
    omega = np.logspace(-2, 3, 200)
    full = robust_performance(C, Gn, W1, W2, omega)
    assert robust_performance_peak(C, Gn, W1, W2, omega) == (full.peak, full.peak_frequency)
    with pytest.raises(ModelError, match="stabiliz"):
        robust_performance_peak(-C, Gn, W1, W2, omega)
