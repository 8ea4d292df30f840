"""Foundation shared by every stage: errors, artifacts, locks, system checks, progress."""

from .errors import (
    ToolkitError,
    DataError,
    ModelError,
    ConfigError,
    AssumptionError,
    DesignError,
    ArtifactError,
    LockError,
)
import importlib

# Everything but the errors is loaded on first use (PEP 562): the errors are what every module
# and `ilc --help` need, and the rest pulls in numpy (0.15-0.2 s of every command's start).
_LAZY = {
    **dict.fromkeys(("Artifact", "atomic_write", "check_output", "remove_stale_temporaries", "sha256_file",
                     "write_artifact", "read_artifact", "read_system", "encode_system", "decode_system",
                     "encode_array", "decode_array"), "artifacts"),
    **dict.fromkeys(("artifact_lock", "case_lock"), "locks"),
    **dict.fromkeys(("as_lti", "as_statespace", "check_siso", "freqresp", "is_stable", "poles", "sample_time"),
                    "lti"),
    **dict.fromkeys(("progress", "status", "set_quiet", "get_logger"), "progress"),
}


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "ToolkitError",
    "DataError",
    "ModelError",
    "ConfigError",
    "AssumptionError",
    "DesignError",
    "ArtifactError",
    "LockError",
    "Artifact",
    "atomic_write",
    "check_output",
    "remove_stale_temporaries",
    "sha256_file",
    "write_artifact",
    "read_artifact",
    "read_system",
    "encode_system",
    "decode_system",
    "encode_array",
    "decode_array",
    "case_lock",
    "artifact_lock",
    "as_lti",
    "as_statespace",
    "check_siso",
    "freqresp",
    "is_stable",
    "poles",
    "sample_time",
    "progress",
    "status",
    "set_quiet",
    "get_logger",
]
