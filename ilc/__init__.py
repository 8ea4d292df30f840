"""The ILC simulator: robust ILC trials, classical ILC laws, the 2-DOF manipulator, adaptive ILC."""

from .sampled import HOLDS, FiniteResponse, SampledLoop, finite_response, hold_equivalent, sampled_loop
from .robust_ilc import Contraction, RobustILCResult, frequency_contraction, limit_error, rms, robust_ilc, sup
from .records import merge_arrays, split_arrays

__all__ = [
    "HOLDS",
    "FiniteResponse",
    "SampledLoop",
    "finite_response",
    "hold_equivalent",
    "sampled_loop",
    "Contraction",
    "RobustILCResult",
    "frequency_contraction",
    "limit_error",
    "rms",
    "sup",
    "robust_ilc",
    "merge_arrays",
    "split_arrays",
]
