"""The ``ilc`` command line: one subcommand per stage, wiring stages and nothing else."""

__all__ = ["main"]

from .main import main
