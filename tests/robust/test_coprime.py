import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import freqresp, is_stable
from robust.coprime import CoprimeFactors, coprime_factors

GN = ilcdata.load_model("thesis-g2r")
W = np.logspace(-2, 4, 200)


def test_stable_thesis_plant_gives_the_internal_model_case():
    # Thesis sec. 5.5: N1 = Gn, N2 = 1, X = 0, Y = 1, from the same formulas with F = H = 0.
    f = coprime_factors(GN)
    assert f.method == "zero" and f.stable_plant_case
    np.testing.assert_allclose(freqresp(f.N1, W), freqresp(GN, W), rtol=1e-10)
    assert (f.N2.nstates, f.X.nstates, f.Y.nstates) == (0, 0, 0)
    assert (f.N2.D[0, 0], f.X.D[0, 0], f.Y.D[0, 0]) == (1.0, 0.0, 1.0)
    assert f.bezout_residual < 1e-9  # issue 3 acceptance


@pytest.mark.parametrize("method, kwargs", [("lqr", {}), ("place", {"poles": [-1, -2, -3], "observer_poles": [-4, -5, -6]})])
def test_unstable_plant_factors_are_stable_coprime_and_satisfy_bezout(method, kwargs):
    G = control.tf([1.0, 2.0, 3.0], [1.0, -1.0, -2.0, 0.5])  # poles 2, ~-1.2, ~0.2
    f = coprime_factors(G, method, **kwargs)
    for sys in (f.N1, f.N2, f.X, f.Y):
        assert is_stable(sys)
    # Gn = N1 / N2 and the measured Bezout residual is what it claims.
    np.testing.assert_allclose(freqresp(f.N1, W) / freqresp(f.N2, W), freqresp(G, W), rtol=1e-9)
    bezout = freqresp(f.N1, W) * freqresp(f.X, W) + freqresp(f.N2, W) * freqresp(f.Y, W) - 1
    assert np.abs(bezout).max() < 1e-9 and f.bezout_residual < 1e-9
    if method == "place":
        np.testing.assert_allclose(np.sort(np.linalg.eigvals(f.plant.A + f.plant.B @ f.F).real), [-3, -2, -1])


def test_discrete_plant_with_pole_on_the_unit_circle_uses_lqr():
    f = coprime_factors(control.tf([1.0, 0.5], [1.0, -1.5, 0.5], 0.1))   # poles 1 and 0.5
    assert f.method == "lqr"
    assert np.all(np.abs(np.linalg.eigvals(f.N1.A)) < 1)
    assert f.bezout_residual < 1e-9


def test_round_trip():
    f = coprime_factors(control.tf([1.0], [1.0, -1.0]))
    g = CoprimeFactors.from_dict(f.to_dict())
    np.testing.assert_array_equal(g.F, f.F)
    np.testing.assert_array_equal(g.N1.A, f.N1.A)
    assert g.bezout_residual == f.bezout_residual and g.method == f.method


def test_errors():
    with pytest.raises(ModelError, match="G is not stable: F = 0, H = 0 do not stabilize it"):
        coprime_factors(control.tf([1.0], [1.0, -1.0]), "zero")
    with pytest.raises(ConfigError, match="unknown 'pole'"):
        coprime_factors(GN, "pole")
    with pytest.raises(ConfigError, match="'poles': method='place' needs 3 poles"):
        coprime_factors(GN, "place", poles=[-1.0])
    with pytest.raises(ModelError, match="expected a SISO system"):
        coprime_factors(control.ss(-np.eye(2), np.ones((2, 1)), np.eye(2), np.zeros((2, 1))))
