"""The warning category of the identification stage."""

__all__ = ["IdentificationWarning"]


class IdentificationWarning(UserWarning):
    """A valid but doubtful identification result; the message says the remedy."""
