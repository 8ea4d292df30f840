"""The toolkit's exceptions.

Every error the toolkit raises on purpose derives from :class:`ToolkitError` and from the
builtin that fits it, so callers can catch either ``ValueError`` or the specific class. The
command line turns a :class:`ToolkitError` into a one-line message and exit code 2.
"""

__all__ = [
    "ToolkitError",
    "DataError",
    "ModelError",
    "ConfigError",
    "AssumptionError",
    "DesignError",
    "ArtifactError",
    "LockError",
]


class ToolkitError(Exception):
    """Base of every error the toolkit raises deliberately."""


class DataError(ToolkitError, ValueError):
    """Experiment data or another input file is missing, malformed or unusable."""


class ModelError(ToolkitError, ValueError):
    """A system, weight or block structure is not of the kind an algorithm needs."""


class ConfigError(ToolkitError, ValueError):
    """An option, order range or configuration key is invalid."""


class AssumptionError(ModelError):
    """A theorem's assumption fails (e.g. D12 rank in H-infinity synthesis)."""


class DesignError(ToolkitError, RuntimeError):
    """A numerical design step failed and produced no usable result."""


class ArtifactError(DataError):
    """An artifact file is missing, corrupt, or of another kind than expected."""


class LockError(ToolkitError, RuntimeError):
    """A case directory or artifact is in use by another process (the command line exits 4)."""
