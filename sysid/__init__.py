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
from .mimo_record import MimoRecord, read_mimo_record, write_mimo_record
from .nonlinear_rig import NonlinearPlant, NonlinearRig
from .arx import MimoArxModel, MimoArxSweep, arx_mimo, arx_mimo_sweep
from .mimo import (
    Coupling, MimoIdentification, MimoIndirectResult, MimoOrderRow, MimoSetpointFollowing, controller_system, coupling,
    identify_mimo, indirect_mimo, record_controllers, setpoint_following_mimo,
)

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

# Multi-channel identification (the 2-DOF arm as the rig, issue 14)
__all__ += [
    "MimoRecord",
    "read_mimo_record",
    "write_mimo_record",
    "NonlinearPlant",
    "NonlinearRig",
    "MimoArxModel",
    "MimoArxSweep",
    "arx_mimo",
    "arx_mimo_sweep",
    "MimoIndirectResult",
    "indirect_mimo",
    "MimoSetpointFollowing",
    "setpoint_following_mimo",
    "Coupling",
    "coupling",
    "MimoOrderRow",
    "MimoIdentification",
    "identify_mimo",
    "controller_system",
    "record_controllers",
]
