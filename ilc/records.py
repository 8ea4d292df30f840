"""Results as artifacts: long arrays go to the ``.npz`` sidecar, everything else to JSON.

A result's ``to_dict()`` keeps its long signals as numpy arrays (lossless); :func:`split_arrays`
replaces each by a reference ``{"$array": name}`` and returns the arrays for
``ilcbase.artifacts.write_artifact(..., arrays=...)``. :func:`merge_arrays` undoes it, so
``from_dict(merge_arrays(*split_arrays(r.to_dict())))`` rebuilds the result exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ilcbase.artifacts import read_artifact
from ilcbase.errors import ArtifactError

__all__ = ["split_arrays", "merge_arrays", "read_trials", "read_adaptive"]

_REF = "$array"


def split_arrays(record: Any, prefix: str = "") -> tuple[Any, dict[str, np.ndarray]]:
    """(payload without arrays, {dotted name: array}) of a nested dict/list record."""
    arrays: dict[str, np.ndarray] = {}
    return _split(record, prefix, arrays), arrays


def merge_arrays(payload: Any, arrays: dict[str, np.ndarray]) -> Any:
    """Inverse of :func:`split_arrays`; raises if a referenced array is missing."""
    if isinstance(payload, dict):
        if set(payload) == {_REF}:
            name = payload[_REF]
            if name not in arrays:
                raise ArtifactError(f"array '{name}' is referenced by the payload but not stored")
            return np.asarray(arrays[name])
        return {key: merge_arrays(value, arrays) for key, value in payload.items()}
    if isinstance(payload, list):
        return [merge_arrays(value, arrays) for value in payload]
    return payload


def _split(value, path: str, arrays: dict) -> Any:
    if isinstance(value, np.ndarray):
        arrays[path] = value
        return {_REF: path}
    if isinstance(value, dict):
        return {key: _split(item, f"{path}.{key}" if path else str(key), arrays) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_split(item, f"{path}.{i}", arrays) for i, item in enumerate(value)]
    return value


def read_trials(path):
    """The :class:`ilc.RobustILCResult` (and the Monte Carlo result or None) of a "trials"
    artifact written by ``ilc simulate``."""
    from .montecarlo import MonteCarloResult
    from .robust_ilc import RobustILCResult

    artifact = read_artifact(path, "trials")
    trials = RobustILCResult.from_dict(merge_arrays(artifact.payload["trials"], artifact.arrays))
    mc = artifact.payload.get("monte_carlo")
    return trials, None if mc is None else MonteCarloResult.from_dict(merge_arrays(mc, artifact.arrays))


def read_adaptive(path):
    """The :class:`ilc.AdaptiveILCResult` of an "adaptive" artifact written by ``ilc adaptive``."""
    from .adaptive import AdaptiveILCResult

    artifact = read_artifact(path, "adaptive")
    return AdaptiveILCResult.from_dict(merge_arrays(artifact.payload["adaptive"], artifact.arrays))
