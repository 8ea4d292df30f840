"""Progress bars and logging shared by the stages.

Stages call :func:`progress` around their loops (order sweep, D-K iterations, ILC trials);
the command line decides whether anything is shown (``--quiet``) and where logs go.
"""

from __future__ import annotations

import logging
import sys
from typing import Iterable, TypeVar

from tqdm import tqdm

__all__ = ["progress", "status", "set_quiet", "is_quiet", "get_logger"]

_T = TypeVar("_T")
_state = {"quiet": False}


def set_quiet(quiet: bool) -> None:
    """Show (False) or hide (True) progress bars and status lines for the rest of the process."""
    _state["quiet"] = bool(quiet)


def is_quiet() -> bool:
    return _state["quiet"]


def progress(iterable: Iterable[_T] | None = None, *, total: int | None = None, desc: str = "", unit: str = "it"):
    """A tqdm bar on stderr; silent under :func:`set_quiet` and when stderr is not a terminal
    (a redrawn bar in a CI log is noise; :func:`status` lines are what logs get)."""
    return tqdm(iterable, total=total, desc=desc, unit=unit, file=sys.stderr,
                disable=_state["quiet"] or not sys.stderr.isatty(), leave=False, dynamic_ncols=True)


def status(line: str) -> None:
    """One progress line on stderr (e.g. one per D-K iteration), unless quiet; also logged at INFO
    (logger "ilc.status"), so a run's log file holds the lines the console showed."""
    logging.getLogger("ilc.status").info(line)
    if not _state["quiet"]:
        print(line, file=sys.stderr, flush=True)


def get_logger(name: str) -> logging.Logger:
    """The logger of a toolkit module; the command line attaches the handlers."""
    return logging.getLogger(f"ilc.{name}")
