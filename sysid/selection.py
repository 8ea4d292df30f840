"""Order selection as users of MATLAB's System Identification Toolbox know it, and residual tests.

Information criteria of a model with d parameters whose mean squared prediction error on N
samples is V (Ljung, *System Identification*, 2nd ed., sec. 16.4; MATLAB ``aic``, ``fpe``)::

    AIC = N ln V + 2 d + N (ln 2 pi + 1)          (Akaike 1974; MATLAB's raw AIC)
    FPE = V (1 + d/N) / (1 - d/N)                 (Akaike's final prediction error)
    MDL = N ln V + d ln N + N (ln 2 pi + 1)       (Rissanen 1978; MATLAB's BIC)

V is each model's own criterion (the ARX equation error, the OE simulation error, the BJ
prediction error), so a criterion ranks the orders of one kind of fit. Which kind of fit (route
and structure, e.g. the indirect route's OE) is used is decided first, by the validation fit
(4.3) that every candidate shares: the kind of the best validated candidate. The rule then
picks the order among that kind's candidates.

Selection rules (``select``):

- ``"parsimony"`` (default): the lowest order whose validation fit is within ``tolerance``
  percentage points (0.5) of the best. Validation fits of neighbouring orders differ by
  hundredths of a point once the model is good; taking the best alone picks the top of the
  range on noisy data (a third-order plant became a 17-state model). Among those, only models
  whose residuals are no more correlated with the input than the best of their kind allows are
  taken: residuals correlated with past inputs are input dynamics the model leaves out (Ljung
  sec. 16.6), which a set-point-following fit cannot see where the records do not excite them.
  The test is relative, N sum r_eu^2 <= (lowest of the kind) + the 99 % quantile of chi^2,
  because a quantized encoder leaves a floor of correlation that no order removes.
- ``"fit"``: the best validation fit (the thesis's choice in Tables 4.1/4.2).
- ``"aic"``, ``"mdl"``, ``"fpe"``: the criterion's minimum.

In every rule a candidate with a stable plant beats one with an unstable plant when both
qualify, and a choice at an end of the order range is reported (a warning), since an order
beyond the range might be better.

Residual tests (Ljung sec. 16.6; MATLAB ``resid``): the normalized auto-correlation of the
residuals r_ee(k), k = 1..M, and their cross-correlation with the input r_eu(k), k = k0..M
(input before residual). Each is shown against the 99 % band +-2.576/sqrt(N) of white
residuals uncorrelated with the input (MATLAB's plot); the pass/fail decision is Ljung's
portmanteau test, N sum_k r(k)^2 below the 99 % quantile of chi^2 with as many degrees of
freedom as lags (eqs. 16.67-16.69): with 26 lags, "every lag inside its 99 % band" would
reject a perfect model one time in four.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.stats

from ilcbase.errors import ConfigError, DataError

from ._warning import IdentificationWarning

__all__ = ["SELECTION_RULES", "information_criteria", "select_candidate", "ResidualTest", "residual_test"]

SELECTION_RULES = ("parsimony", "fit", "aic", "mdl", "fpe")
_Z99 = 2.5758293035489004  # two-sided 99 % quantile of the standard normal distribution


def information_criteria(loss: float, n_parameters: int, n_samples: int) -> dict[str, float]:
    """AIC, FPE and MDL of a fit (module docstring); ``loss`` is the mean squared prediction error."""
    if not (loss > 0 and math.isfinite(loss)):
        return {"aic": math.inf, "fpe": math.inf, "mdl": math.inf}
    n, d = float(n_samples), float(n_parameters)
    constant = n * (math.log(2 * math.pi) + 1.0)
    fpe = loss * (1 + d / n) / (1 - d / n) if d < n else math.inf
    return {"aic": n * math.log(loss) + 2 * d + constant, "fpe": fpe,
            "mdl": n * math.log(loss) + d * math.log(n) + constant}


def select_candidate(rows: Sequence[Any], select: str = "parsimony", tolerance: float = 0.5,
                     orders: Sequence[int] | None = None) -> tuple[Any, str]:
    """Pick one row of an order table by a rule of the module docstring.

    Parameters
    ----------
    rows : sequence
        Objects with ``order``, ``fit``, ``validation_fit`` (None when not validated),
        ``stable``, ``aic``, ``fpe``, ``mdl``, ``cross_statistic`` and ``cross_threshold`` (the
        residual test, None when it could not be made).
    select : str
        One of :data:`SELECTION_RULES`.
    tolerance : float
        Percentage points below the best validation fit that ``"parsimony"`` accepts.
    orders : sequence of int, optional
        The order range swept, for the edge-of-range warning.

    Returns
    -------
    row, reason : the chosen row and a sentence saying why.
    """
    if select not in SELECTION_RULES:
        raise ConfigError(f"'select': {select!r}; expected one of {', '.join(SELECTION_RULES)}")
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance >= 0):
        raise ConfigError(f"'tolerance': {tolerance!r}; expected a number of percentage points >= 0")
    valid = [r for r in rows if r.validation_fit is not None and math.isfinite(r.validation_fit)]
    if not valid:
        raise DataError("order selection: no candidate could be validated (every model is unstable)")
    top = max(valid, key=lambda r: r.validation_fit)
    best = top.validation_fit
    kind = (getattr(top, "route", ""), top.fit)
    same = [r for r in valid if (getattr(r, "route", ""), r.fit) == kind]
    label = f"{kind[0]} {kind[1]}".strip()
    if select == "fit":
        chosen, reason = top, f"best validation fit (4.3), {best:.4f} %"
    elif select == "parsimony":
        pool = [r for r in same if r.validation_fit >= best - tolerance]
        explained = _explained(pool, same)
        chosen = _prefer_stable(explained or pool, key=lambda r: (r.order, -r.validation_fit))
        reason = (f"fit {label} has the best validation fit ({best:.4f} %); its lowest order within {tolerance:g} "
                  "points of it" + (" whose residuals are no more correlated with the input than its best order's "
                                    "(99 %)" if explained else "; no residual test available"))
    else:
        chosen = _prefer_stable(same, key=lambda r: math.inf if getattr(r, select) is None else getattr(r, select))
        reason = f"fit {label} has the best validation fit ({best:.4f} %); its lowest {select.upper()}"
    _warn_at_edge(chosen, orders)
    return chosen, reason


def _explained(pool, same):
    """Rows of ``pool`` whose residual-input correlation is within the 99 % quantile of the kind's lowest."""
    stats = [getattr(r, "cross_statistic", None) for r in same]
    stats = [v for v in stats if v is not None and math.isfinite(v)]
    if not stats:
        return []
    floor = min(stats)
    return [r for r in pool if getattr(r, "cross_statistic", None) is not None
            and r.cross_statistic <= floor + r.cross_threshold]


def _prefer_stable(pool, key):
    stable = [r for r in pool if r.stable]
    return min(stable or pool, key=key)


def _warn_at_edge(row, orders) -> None:
    if not orders or len(orders) < 2:
        return
    low, high = min(orders), max(orders)
    if row.order == high:
        side, hint = "highest", f"a higher order may fit better; extend the range beyond {high}"
    elif row.order == low and low > 1:
        side, hint = "lowest", f"a lower order may do as well; extend the range below {low}"
    else:
        return
    warnings.warn(f"order selection: the chosen order {row.order} is the {side} of the range {low}:{high}; "
                  f"{hint} (--orders)", IdentificationWarning, stacklevel=3)


@dataclass(frozen=True, eq=False)
class ResidualTest:
    """Whiteness and independence of the residuals of a model (MATLAB ``resid``), 99 % bounds.

    Attributes
    ----------
    lags : ndarray
        1..M for the auto-correlation.
    autocorrelation : ndarray
        r_ee(k) / r_ee(0), k = 1..M.
    cross_lags : ndarray
        k0..M: the input leads the residual by k samples.
    cross_correlation : ndarray
        r_eu(k) / sqrt(r_ee(0) r_uu(0)).
    bound : float
        2.576 / sqrt(N), the 99 % band of a white sequence of N samples.
    input : str
        Name of the input column the residuals are tested against.
    white, independent : bool
        Ljung's portmanteau tests at 99 % (module docstring).
    auto_statistic, cross_statistic : float
        N sum r_ee(k)^2 and N sum r_eu(k)^2.
    auto_threshold, cross_threshold : float
        The 99 % quantiles of chi^2 they are compared with.
    """

    lags: np.ndarray
    autocorrelation: np.ndarray
    cross_lags: np.ndarray
    cross_correlation: np.ndarray
    bound: float
    input: str
    white: bool
    independent: bool
    auto_statistic: float = math.nan
    cross_statistic: float = math.nan
    auto_threshold: float = math.nan
    cross_threshold: float = math.nan

    @property
    def worst_autocorrelation(self) -> float:
        """max |r_ee(k)| / bound (above 1: outside the band)."""
        return float(np.max(np.abs(self.autocorrelation)) / self.bound)

    @property
    def worst_cross_correlation(self) -> float:
        return float(np.max(np.abs(self.cross_correlation)) / self.bound)

    def to_dict(self) -> dict[str, Any]:
        return {"lags": self.lags.tolist(), "autocorrelation": self.autocorrelation.tolist(),
                "cross_lags": self.cross_lags.tolist(), "cross_correlation": self.cross_correlation.tolist(),
                "bound": self.bound, "input": self.input, "white": self.white, "independent": self.independent,
                "auto_statistic": self.auto_statistic, "cross_statistic": self.cross_statistic,
                "auto_threshold": self.auto_threshold, "cross_threshold": self.cross_threshold,
                "worst_autocorrelation": self.worst_autocorrelation,
                "worst_cross_correlation": self.worst_cross_correlation}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "ResidualTest":
        arrays = {k: np.asarray(data[k], float) for k in ("autocorrelation", "cross_correlation")}
        stats = {k: float(data.get(k, math.nan)) for k in ("auto_statistic", "cross_statistic", "auto_threshold",
                                                             "cross_threshold")}
        return cls(lags=np.asarray(data["lags"], int), cross_lags=np.asarray(data["cross_lags"], int),
                   bound=float(data["bound"]), input=data["input"], white=bool(data["white"]),
                   independent=bool(data["independent"]), **arrays, **stats)


def residual_test(residuals, inputs, *, lags: int = 25, first_cross_lag: int = 0,
                  input: str = "u") -> ResidualTest:
    """Auto-correlation of ``residuals`` and their cross-correlation with ``inputs`` (module docstring).

    Parameters
    ----------
    residuals, inputs : array_like, shape (N,)
    lags : int
        M, the largest lag (MATLAB's default 25).
    first_cross_lag : int
        k0: 0 for an external input such as the set-point; 1 for a plant input u under feedback,
        which depends on the present residual through the controller.
    input : str
        Name of the input, stored in the result.
    """
    e = np.asarray(residuals, dtype=float)
    x = np.asarray(inputs, dtype=float)
    if e.ndim != 1 or e.shape != x.shape or e.size <= 2 * lags:
        raise DataError(f"residual test: residuals of shape {e.shape} and input of shape {x.shape}; expected equal "
                        f"1-D shapes longer than {2 * lags} samples")
    e, x = e - e.mean(), x - x.mean()
    n = e.size
    ree0, rxx0 = float(e @ e), float(x @ x)
    if ree0 == 0 or rxx0 == 0:
        raise DataError("residual test: the residuals or the input are constant; nothing to correlate")
    k = np.arange(1, lags + 1)
    auto = np.array([e[j:] @ e[:n - j] for j in k]) / ree0
    ck = np.arange(first_cross_lag, lags + 1)
    cross = np.array([e[j:] @ x[:n - j] for j in ck]) / math.sqrt(ree0 * rxx0)
    bound = _Z99 / math.sqrt(n)
    q_auto, q_cross = (float(scipy.stats.chi2.ppf(0.99, m)) for m in (auto.size, cross.size))
    s_auto, s_cross = float(n * auto @ auto), float(n * cross @ cross)
    return ResidualTest(k, auto, ck, cross, bound, input, s_auto <= q_auto, s_cross <= q_cross,
                        s_auto, s_cross, q_auto, q_cross)
