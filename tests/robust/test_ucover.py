"""robust.ucover: the uncertainty weight W2 that covers a set of plants (MATLAB ucover)."""

import control
import numpy as np
import pytest

import ilcdata
from ilcbase.errors import ConfigError, DataError
from ilcbase.lti import freqresp, is_stable
from robust import perturbed_plant, ucover
from robust.ucover import CoverResult

OMEGA = np.logspace(-2, 4, 2000)   # issue 10: 2,000 points from 1e-2 to 1e4 rad/s


def _relative_error(G, Gn, omega=OMEGA):
    return np.abs(freqresp(G, omega)[:, 0, 0] / freqresp(Gn, omega)[:, 0, 0] - 1)


@pytest.fixture(scope="module")
def thesis_cover():
    return ucover([ilcdata.load_model("thesis-g2")], ilcdata.load_model("thesis-g2r"), 3, omega=OMEGA)


def test_cover_of_the_identified_plant_against_the_nominal(thesis_cover):
    G, Gn = ilcdata.load_model("thesis-g2"), ilcdata.load_model("thesis-g2r")   # (4.5) against (4.11)
    cover = thesis_cover
    assert cover.order <= 3
    # checked independently of the fit, on the stated grid: every point covered
    ratio = _relative_error(G, Gn) / np.abs(freqresp(cover.system, OMEGA)[:, 0, 0])
    assert np.max(ratio) <= 1.0 and cover.peak_ratio <= 1.0
    # W2 is stable and minimum phase, as a weight of (5.8) must be
    zeros = np.asarray(control.zeros(cover.system))
    assert is_stable(cover.system) and np.all(zeros.real < 0)
    # the thesis's W2 (5.10) does not cover (4.5): 1.27 near 842 rad/s (the Nyquist-frequency pair)
    thesis = _relative_error(G, Gn) / np.abs(freqresp(ilcdata.load_model("thesis-w2"), OMEGA)[:, 0, 0])
    assert np.max(thesis) == pytest.approx(1.27, abs=0.01)
    assert 800 < OMEGA[np.argmax(thesis)] < 900


def test_cover_of_plants_made_by_a_weight_finds_that_weight():
    Gn = ilcdata.load_model("thesis-g2r")
    W = control.tf([0.01, 0.5], [0.005, 1.0])   # (5.10)
    plants = [perturbed_plant(Gn, W, delta) for delta in (1.0, -1.0, 0.5)]
    omega = np.logspace(-2, 4, 600)
    cover = ucover(plants, Gn, 3, omega=omega)
    # the envelope is |W| itself: a first-order cover matches it within a fraction of a dB
    assert cover.order == 1 and cover.overbound < 0.2
    np.testing.assert_allclose(cover.weight, np.abs(freqresp(W, omega)[:, 0, 0]), rtol=0.05)
    assert cover.n_plants == 3


def test_frequency_responses_on_a_stated_grid_give_the_same_cover():
    Gn = ilcdata.load_model("thesis-g2r")
    W = control.tf([0.01, 0.5], [0.005, 1.0])
    plants = [perturbed_plant(Gn, W, delta) for delta in (1.0, -0.7)]
    omega = np.logspace(-2, 4, 400)
    from_systems = ucover(plants, Gn, 2, omega=omega)
    responses = np.column_stack([freqresp(G, omega)[:, 0, 0] for G in plants])
    from_arrays = ucover(responses, freqresp(Gn, omega)[:, 0, 0], 2, omega=omega)
    np.testing.assert_allclose(from_arrays.weight, from_systems.weight, rtol=1e-9)
    assert np.max(from_arrays.covers(responses, freqresp(Gn, omega)[:, 0, 0])) <= 1.0
    back = CoverResult.from_dict(from_arrays.to_dict())
    np.testing.assert_array_equal(back.weight, from_arrays.weight) and back.order == from_arrays.order


def test_ucover_errors():
    Gn = ilcdata.load_model("thesis-g2r")
    with pytest.raises(ConfigError, match=r"ucover: 'order': -1; expected an integer >= 0"):
        ucover([Gn], Gn, -1)
    with pytest.raises(ConfigError, match=r"ucover: plants given as frequency responses need their grid 'omega'"):
        ucover(np.ones((5, 1)), np.ones(5), 1)
    with pytest.raises(DataError, match=r"ucover: every plant equals the nominal on the grid"):
        ucover([Gn], Gn, 1, omega=np.logspace(-1, 2, 50))
    with pytest.raises(DataError, match=r"ucover: plant responses have 5 rows for 50 frequencies"):
        ucover(np.ones((5, 1)), np.ones(50), 1, omega=np.logspace(-1, 2, 50))
    with pytest.raises(ConfigError, match=r"ucover: 'plants': dict; expected a non-empty sequence of systems"):
        ucover({}, Gn, 1)


DT = 0.004   # the rig's sample time
# 2,000 unit-circle frequencies from 1e-2 rad/s to just below the Nyquist frequency pi/DT
UNIT_CIRCLE = np.logspace(-2, np.log10(np.pi / DT), 2001)[:-1]


def _digital_relative_error(G, Gn, omega=UNIT_CIRCLE):
    from robust import zoh

    return np.abs(freqresp(zoh(G, DT), omega)[:, 0, 0] / freqresp(zoh(Gn, DT), omega)[:, 0, 0] - 1)


def test_a_digital_cover_holds_for_the_zoh_models_through_tustin_on_the_unit_circle():
    from robust import tustin

    G, Gn = ilcdata.load_model("thesis-g2"), ilcdata.load_model("thesis-g2r")   # (4.5) against (4.11)
    cover = ucover([G], Gn, 3, dt=DT)
    assert cover.dt == DT and cover.omega[-1] < np.pi / DT and cover.order <= 3
    # independent check: the Tustin-discretized W2 evaluated on the unit circle (no nu map used)
    W2d = tustin(cover.system, DT)
    ratio = _digital_relative_error(G, Gn) / np.abs(freqresp(W2d, UNIT_CIRCLE)[:, 0, 0])
    assert np.max(ratio) <= 1.0
    np.testing.assert_allclose(cover.weight, np.abs(freqresp(W2d, cover.omega)[:, 0, 0]), rtol=1e-9)
    np.testing.assert_allclose(cover.relative[:, 0], _digital_relative_error(G, Gn, cover.omega), rtol=1e-9)
    # the thesis's W2 does not cover the 4 ms ZOH models (issue 10: 1.63 near (4.5)'s resonance)
    thesis = _digital_relative_error(G, Gn) / np.abs(freqresp(tustin(ilcdata.load_model("thesis-w2"), DT),
                                                              UNIT_CIRCLE)[:, 0, 0])
    assert np.max(thesis) == pytest.approx(1.63, abs=0.01)


def test_a_minimum_weight_is_kept_and_the_plants_still_covered():
    from robust import tustin

    # a plant of our own: second-order lag with a lightly damped mode the nominal omits
    Gn = control.tf([40.0], [1.0, 12.0, 40.0])
    G = Gn * control.tf([1.0], [1 / 300.0**2, 2 * 0.05 / 300.0, 1.0])
    floor = control.tf([0.01, 0.2], [0.002, 1.0])
    cover = ucover([G], Gn, 3, dt=DT, minimum=floor)
    W2d, Fd = (np.abs(freqresp(tustin(W, DT), UNIT_CIRCLE)[:, 0, 0]) for W in (cover.system, floor))
    assert np.all(W2d >= Fd * (1 - 1e-9))             # the assumption kept
    assert np.max(_digital_relative_error(G, Gn) / W2d) <= 1.0   # the data covered
    np.testing.assert_allclose(cover.minimum, np.abs(freqresp(floor, 2 / DT * np.tan(cover.omega * DT / 2))[:, 0, 0]),
                               rtol=1e-12)
    back = CoverResult.from_dict(cover.to_dict())
    assert back.dt == DT and np.array_equal(back.minimum, cover.minimum) and np.array_equal(back.relative,
                                                                                            cover.relative)


def test_digital_cover_errors():
    Gn = ilcdata.load_model("thesis-g2r")
    G = ilcdata.load_model("thesis-g2")
    with pytest.raises(DataError, match=r"ucover: 'omega' ends at 1000 rad/s; a digital cover at dt = 0.004 s needs "
                                        r"frequencies below the Nyquist frequency 785.398"):
        ucover([G], Gn, 1, dt=DT, omega=np.logspace(-1, 3, 50))
    with pytest.raises(ConfigError, match=r"ucover: 'dt': -1; expected a positive sample time"):
        ucover([G], Gn, 1, dt=-1)
    with pytest.raises(ConfigError, match=r"ucover: 'minimum': expected a continuous weight"):
        ucover([G], Gn, 1, dt=DT, minimum=control.tf([0.5], [1.0, -0.5], DT))


def test_shortfall_names_where_a_weight_fails_to_cover_the_data():
    Gn = ilcdata.load_model("thesis-g2r")
    W = control.tf([0.01, 0.5], [0.005, 1.0])
    plants = [perturbed_plant(Gn, 1.5 * W, 1.0)]   # 1.5 times W: W under-covers by 1.5 everywhere
    omega = np.logspace(-2, 4, 300)
    cover = ucover(plants, Gn, 1, omega=omega)
    short = cover.shortfall(W)
    assert short.peak == pytest.approx(1.5, rel=1e-9) and not short.covers
    assert short.bands == ((omega[0], omega[-1]),)
    wide = cover.shortfall(3 * W)
    assert wide.covers and wide.peak == pytest.approx(0.5, rel=1e-9) and wide.to_dict()["bands"] == []
