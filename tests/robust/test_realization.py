import control
import numpy as np
import pytest

from ilcbase.lti import freqresp
from robust._realization import covering_grid, minimal_realization, relative_mismatch


def test_covering_grid_spans_poles_and_zeros_and_stops_at_nyquist():
    w = covering_grid(control.tf([1.0, 100.0], [1.0, 0.1]))   # pole 0.1, zero 100
    assert w[0] <= 0.1 / 50 and w[-1] >= 100 * 50
    wd = covering_grid(control.tf([1.0], [1.0, -0.5], 0.004))
    assert wd[-1] == pytest.approx(np.pi / 0.004, rel=1e-14)  # logspace end point, to rounding


def test_minimal_realization_removes_exact_cancellations_only():
    g = control.ss(control.tf([1.0], [1.0, 2.0])) * control.ss(control.tf([1.0, 2.0], [1.0, 3.0]))
    assert g.nstates == 2 and minimal_realization(g).nstates == 1
    # a near-cancellation (zero at -2.001) is a real dynamic: it must stay
    near = control.ss(control.tf([1.0], [1.0, 2.0])) * control.ss(control.tf([1.0, 2.001], [1.0, 3.0]))
    kept = minimal_realization(near)
    assert kept.nstates == 2
    w = np.logspace(-2, 3, 100)
    assert relative_mismatch(kept, near, w) < 1e-12
    np.testing.assert_allclose(freqresp(minimal_realization(g), w), freqresp(g, w), rtol=1e-10)
