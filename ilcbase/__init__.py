"""Foundation shared by every stage: errors, artifacts, system checks, progress."""

from .errors import (
    ToolkitError,
    DataError,
    ModelError,
    ConfigError,
    AssumptionError,
    DesignError,
    ArtifactError,
)
from .artifacts import (
    Artifact,
    atomic_write,
    sha256_file,
    write_artifact,
    read_artifact,
    read_system,
    encode_system,
    decode_system,
    encode_array,
    decode_array,
)
from .lti import as_lti, as_statespace, check_siso, freqresp, is_stable, poles, sample_time
from .progress import progress, status, set_quiet, get_logger

__all__ = [
    "ToolkitError",
    "DataError",
    "ModelError",
    "ConfigError",
    "AssumptionError",
    "DesignError",
    "ArtifactError",
    "Artifact",
    "atomic_write",
    "sha256_file",
    "write_artifact",
    "read_artifact",
    "read_system",
    "encode_system",
    "decode_system",
    "encode_array",
    "decode_array",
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
