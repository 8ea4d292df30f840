import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ModelError
from robust.stability import check_stabilizing, closed_loop_poles


def test_closed_loop_poles_match_the_characteristic_polynomial():
    G, C = control.tf([1.0], [1.0, 1.0, 0.0]), control.tf([2.0, 1.0], [1.0, 5.0])
    # 1 + C G = 0  <=>  s (s + 1)(s + 5) + 2 s + 1 = 0
    expected = np.roots(np.polyadd(np.polymul([1, 1, 0], [1, 5]), [2, 1]))
    np.testing.assert_allclose(np.sort_complex(closed_loop_poles(C, G)), np.sort_complex(expected), rtol=1e-10)


def test_hidden_unstable_mode_is_caught():
    # C cancels the plant's unstable pole: C G = 1/(s+1) looks fine, the loop is not.
    G = control.tf([1.0], [1.0, -1.0])
    C = control.tf([1.0, -1.0], [1.0, 1.0])
    with pytest.raises(ModelError, match=r"C does not stabilize the plant: the loop C G has closed-loop poles \[\(1\+0j\)\]"):
        check_stabilizing(C, G, name="C")


def test_thesis_controller_stabilizes_with_and_without_filter():
    G, C = ilcdata.load_model("thesis-g2r"), ilcdata.load_model("thesis-controller")
    assert np.all(check_stabilizing(C, G).real < 0)
    assert np.all(check_stabilizing(C, G, ilcdata.load_model("thesis-filter")).real < 0)


def test_discrete_loop_and_ill_posed_loop():
    G = control.tf([0.5], [1.0, -0.9], 0.01)
    assert np.all(np.abs(check_stabilizing(control.tf([0.2], [1.0], 0.01), G)) < 1)
    with pytest.raises(ModelError, match="outside the unit circle"):
        check_stabilizing(control.tf([-0.3], [1.0], 0.01), G)
    with pytest.raises(ModelError, match="not well posed"):
        closed_loop_poles(control.tf([-1.0], [1.0]), control.tf([1.0, 0.0], [1.0, 1.0]))
