"""Numbers the thesis reports, with where it reports them.

The "thesis vs this run" table puts each of these beside the value of the run. Values are as
printed in the thesis (see also ``shared/reference/thesis-numbers.md``).
"""

from __future__ import annotations

__all__ = ["BEST_FIT", "REDUCED_MODELS", "REDUCED_DC_GAIN", "CONTROLLER_ORDER", "RP_PEAK", "RP_PEAK_FILTER",
           "RP_VIOLATION_BAND", "RP_LOWER_BOUND"]

# Tables 4.1 and 4.2, square-wave excitation: (best fit %, closed-loop order)
BEST_FIT = {1: (95.4855, 8, "Table 4.1"), 2: (95.8855, 3, "Table 4.2")}

# (4.10), (4.11): numerator and denominator of the order-3 BSPA models
REDUCED_MODELS = {
    1: ([0.007543, 0.3964, 10.48, 149.3], [1, 11.26, 29.28, 1.484], "eq. (4.10)"),
    2: ([8.728e-4, -5.83e-3, 74.27, 2260], [1, 64.89, 574, 412.9], "eq. (4.11)"),
}
REDUCED_DC_GAIN = {1: 149.3 / 1.484, 2: 2260 / 412.9}

CONTROLLER_ORDER = (4, "sec. 5.5")
RP_PEAK = (0.6312, 8.1, "sec. 5.5, fig. 5.18")  # peak, frequency (rad/s, read off the figure)
RP_PEAK_FILTER = (1.0781, "sec. 5.6, fig. 5.19")
RP_VIOLATION_BAND = ((14.0, 22.0), "sec. 5.6")  # "about 14 to 22 rad/s"
RP_LOWER_BOUND = (0.5, "W2(0) = r0 = 0.5, so |W1 S| + |W2 T| >= 0.5 as w -> 0")
