"""Option values shared by the stage commands: systems from files, weights, filters, grids.

One parser per kind of option, so ``--w1``, ``--filter`` or ``--omega`` mean the same thing
in every command: ``--omega`` and ``--omega-check`` are frequency grids LOW:HIGH:N wherever
they appear, ``--dt`` a sample time in seconds, ``--saturation`` a command limit in volts,
``-o/--output`` where the command writes. An option renamed for that is refused with its new
name (:func:`renamed`).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import control
import numpy as np

from ilcbase.artifacts import read_system
from ilcbase.errors import ConfigError

__all__ = ["SYSTEM_KINDS", "WEIGHT_KINDS", "system_file", "weight", "low_pass", "frequency_grid", "count", "renamed"]

SYSTEM_KINDS = ("plant", "nominal", "model", "controller")
WEIGHT_KINDS = ("model", "weight")


def system_file(path: str | Path, option: str, inputs: dict | None = None, kinds=SYSTEM_KINDS):
    """The main system of the file given to ``option``; the file is recorded in ``inputs``."""
    if not Path(path).is_file():
        raise ConfigError(f"{option} '{path}': file not found")
    if inputs is not None:
        inputs[option.lstrip("-")] = str(path)
    return read_system(path, kinds)


def weight(spec: str, option: str, inputs: dict | None = None):
    """A weight: a model file (``.json``), a W1 preset, ``tau=..,r0=..,rinf=..`` (5.10) or TF text."""
    if spec.endswith(".json"):
        return system_file(spec, option, inputs, WEIGHT_KINDS)
    from robust import parse_weight   # here: the options of a cached run need not load robust

    return parse_weight(spec, name=option)


def low_pass(spec: str, option: str = "--filter", inputs: dict | None = None):
    """A filter in the loop: a number is the cut-off of c/(s + c) in rad/s (``10`` for sec. 5.6),
    anything else is read as by :func:`weight`."""
    try:
        cutoff = float(spec)
    except ValueError:
        return weight(spec, option, inputs)
    if not np.isfinite(cutoff) or cutoff <= 0:
        raise ConfigError(f"{option} {spec!r}: a cut-off frequency must be positive (rad/s)")
    return control.tf([cutoff], [1.0, cutoff])


def frequency_grid(text: str, option: str, min_points: int = 3) -> np.ndarray:
    """A log-spaced grid from ``LOW:HIGH:N`` (rad/s)."""
    parts = text.split(":")
    try:
        low, high, count = float(parts[0]), float(parts[1]), int(parts[2])
    except (IndexError, ValueError):
        raise ConfigError(f"{option} {text!r}: expected LOW:HIGH:N, e.g. 1e-3:1e5:3000") from None
    if len(parts) != 3 or not 0 < low < high or count < min_points or not np.isfinite(high):
        raise ConfigError(f"{option} {text!r}: expected 0 < LOW < HIGH and N >= {min_points}, e.g. 1e-3:1e5:3000")
    return np.logspace(np.log10(low), np.log10(high), count)


def count(option: str):
    """An argparse type for a count >= 1 that also reads integral numbers in exponent form
    (``1e3``), so that a huge count reaches the size checks, which state what it would cost."""
    def parse(text: str) -> int:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} {text!r}: expected a whole number >= 1") from None
        if not math.isfinite(value) or value < 1 or value != int(value):
            raise argparse.ArgumentTypeError(f"{option} {text!r}: expected a whole number >= 1")
        return int(value)

    return parse


def renamed(parser: argparse.ArgumentParser, old: str, new: str, meaning: str) -> None:
    """Refuse an option of an earlier version with the name that replaced it.

    The option is hidden from ``--help``; given, it ends the command as argparse's own errors
    do (usage, the message, exit code 2), before any work.
    """
    class Renamed(argparse.Action):
        def __call__(self, parser, namespace, values, option_string=None):
            parser.error(f"{option_string} was renamed {new} ({meaning})")

    parser.add_argument(old, action=Renamed, nargs="?", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
