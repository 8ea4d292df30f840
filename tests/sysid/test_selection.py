"""Information criteria, selection rules, edge warnings and residual tests."""

import math
import warnings
from dataclasses import dataclass

import numpy as np
import pytest

from ilcbase.errors import ConfigError, DataError
from sysid import IdentificationWarning
from sysid.selection import ResidualTest, information_criteria, residual_test, select_candidate


def test_criteria_are_the_textbook_formulas():
    c = information_criteria(0.01, 10, 2000)
    assert c["fpe"] == pytest.approx(0.01 * (1 + 10 / 2000) / (1 - 10 / 2000), rel=1e-14)
    base = 2000 * math.log(0.01) + 2000 * (math.log(2 * math.pi) + 1)
    assert c["aic"] == pytest.approx(base + 20, rel=1e-14)
    assert c["mdl"] == pytest.approx(base + 10 * math.log(2000), rel=1e-14)
    assert information_criteria(0.0, 3, 100)["aic"] == math.inf


@dataclass
class Row:
    order: int
    validation_fit: float
    fit: str = "oe"
    route: str = "discrete"
    stable: bool = True
    aic: float = 0.0
    fpe: float = 0.0
    mdl: float = 0.0
    cross_statistic: float = 10.0
    cross_threshold: float = 45.0


def _rows():
    # validation fits rise by hundredths once the model is good: the thesis's tables look like this
    fits = {3: 97.1, 4: 99.0, 5: 99.55, 6: 99.60, 7: 99.61, 8: 99.62}
    return [Row(n, v, aic=-100 * n + 12 * n * n, mdl=-100 * n + 15 * n * n) for n, v in fits.items()]


def test_parsimony_fit_and_criteria_rules():
    rows = _rows()
    assert select_candidate(rows, "fit")[0].order == 8
    chosen, why = select_candidate(rows, "parsimony", 0.5)
    assert chosen.order == 5 and "within 0.5 points" in why
    assert select_candidate(rows, "parsimony", 0.015)[0].order == 7
    assert select_candidate(rows, "aic")[0].order == 4 and select_candidate(rows, "mdl")[0].order == 3


def test_parsimony_skips_orders_whose_residuals_correlate_with_the_input():
    rows = _rows()
    rows[2].cross_statistic = 400.0   # order 5 leaves input dynamics unexplained
    assert select_candidate(rows, "parsimony", 0.5)[0].order == 6


def test_the_kind_of_fit_comes_from_the_best_validation_fit():
    rows = _rows() + [Row(3, 99.3, fit="arx"), Row(4, 99.0, fit="arx")]
    # ARX order 3 is within 0.5 points of the best, but the best is an OE fit: OE's orders are compared
    assert select_candidate(rows, "parsimony", 0.5)[0].fit == "oe"


def test_a_stable_plant_is_preferred():
    rows = _rows()
    rows[2].stable = False
    assert select_candidate(rows, "parsimony", 0.5)[0].order == 6


def test_edge_of_the_range_warns():
    rows = _rows()
    with pytest.warns(IdentificationWarning, match=r"the chosen order 8 is the highest of the range 3:8; a higher "
                                                   r"order may fit better; extend the range beyond 8"):
        select_candidate(rows, "fit", orders=range(3, 9))
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentificationWarning)
        select_candidate(rows, "parsimony", orders=range(3, 9))   # order 5: inside the range, no warning


def test_selection_errors():
    with pytest.raises(ConfigError, match=r"'select': 'bic'; expected one of parsimony, fit, aic, mdl, fpe"):
        select_candidate(_rows(), "bic")
    with pytest.raises(ConfigError, match=r"'tolerance': -1; expected a number of percentage points >= 0"):
        select_candidate(_rows(), "parsimony", -1)
    with pytest.raises(DataError, match=r"no candidate could be validated"):
        select_candidate([Row(3, None)], "fit")


def test_white_residuals_pass_and_input_dynamics_fail():
    rng = np.random.default_rng(0)
    n = 4000
    u = rng.standard_normal(n)
    white = rng.standard_normal(n)
    test = residual_test(white, u)
    assert test.white and test.independent and test.bound == pytest.approx(2.5758 / math.sqrt(n), rel=1e-4)
    # a residual that still contains a delayed copy of the input: dynamics the model left out
    leaky = white + 0.2 * np.r_[0.0, 0.0, u[:-2]]
    failed = residual_test(leaky, u, first_cross_lag=1)
    assert not failed.independent and failed.worst_cross_correlation > 3
    assert failed.cross_lags[0] == 1 and failed.cross_statistic > failed.cross_threshold
    assert ResidualTest.from_dict(failed.to_dict()).to_dict() == failed.to_dict()


def test_portmanteau_keeps_the_false_alarm_rate_near_one_percent():
    # 26 lags each inside its own 99 % band would reject a white sequence ~23 % of the time;
    # Ljung's chi-square statistic rejects it ~1 % of the time
    rng = np.random.default_rng(11)
    rejected = sum(not residual_test(rng.standard_normal(1000), rng.standard_normal(1000)).independent
                   for _ in range(300))
    assert rejected <= 12   # 1 % of 300 is 3; binomial 99.9 % upper bound is about 10


def test_residual_test_errors():
    with pytest.raises(DataError, match=r"residual test: residuals of shape \(30,\) and input of shape \(30,\); "
                                        r"expected equal 1-D shapes longer than 50 samples"):
        residual_test(np.ones(30), np.ones(30))
