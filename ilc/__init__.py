"""The ILC simulator: robust ILC trials, classical ILC laws, the 2-DOF manipulator, adaptive ILC."""

from .sampled import HOLDS, FiniteResponse, SampledLoop, finite_response, hold_equivalent, loop_poles, sampled_loop
from .robust_ilc import Contraction, RobustILCResult, frequency_contraction, limit_error, rms, robust_ilc, sup
from .classical import (
    ClassicalILCResult, UpdateLaw, classical_ilc, contraction_factor, d_type, initial_error_limit, pd_type, pid_type,
)
from .montecarlo import MonteCarloResult, monte_carlo, random_delta
from .records import merge_arrays, split_arrays

__all__ = [
    "HOLDS",
    "FiniteResponse",
    "SampledLoop",
    "finite_response",
    "hold_equivalent",
    "loop_poles",
    "sampled_loop",
    "Contraction",
    "RobustILCResult",
    "frequency_contraction",
    "limit_error",
    "rms",
    "sup",
    "robust_ilc",
    "MonteCarloResult",
    "monte_carlo",
    "random_delta",
    "UpdateLaw",
    "d_type",
    "pd_type",
    "pid_type",
    "contraction_factor",
    "initial_error_limit",
    "ClassicalILCResult",
    "classical_ilc",
    "merge_arrays",
    "split_arrays",
]
