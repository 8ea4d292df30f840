"""Closed-loop identification: experiment data, excitation, ARX, d2c, indirect plant recovery."""

from .record import COLUMNS, UNITS, Record, read_record, write_record
from .excitation import square_wave, varying_square_wave, settling_time
from .controller import PDController, pd_controller, digital_controller
from .rig import VirtualRig
from .arx import ArxModel, ArxSweep, arx, arx_sweep, order_range
from .fit import Comparison, compare, fit_percent, simulate
from .d2c import d2c, discrete_to_continuous
from .closed_loop import IndirectResult, indirect, direct
from .validation import SetpointFollowing, setpoint_following
from .identify import Identification, OrderRow, identify, record_controller

__all__ = [
    "COLUMNS",
    "UNITS",
    "Record",
    "read_record",
    "write_record",
    "square_wave",
    "varying_square_wave",
    "settling_time",
    "PDController",
    "pd_controller",
    "digital_controller",
    "VirtualRig",
    "ArxModel",
    "ArxSweep",
    "arx",
    "arx_sweep",
    "order_range",
    "Comparison",
    "compare",
    "fit_percent",
    "simulate",
    "d2c",
    "discrete_to_continuous",
    "IndirectResult",
    "indirect",
    "direct",
    "SetpointFollowing",
    "setpoint_following",
    "Identification",
    "OrderRow",
    "identify",
    "record_controller",
]
