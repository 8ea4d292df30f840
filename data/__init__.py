"""Bundled data: virtual-rig experiment records and the thesis's reference models.

Installed as the package ``ilcdata``; :func:`path` finds a file whether the toolkit runs
from a checkout or from an installed wheel. ``README.md`` in this directory says how every
file was made and how to regenerate it.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ilcbase.errors import DataError

__all__ = ["path", "names", "load_model"]


def path(name: str) -> Path:
    """Path of a bundled file, e.g. ``path("thesis-g2r.json")``."""
    candidate = Path(str(resources.files(__name__).joinpath(name)))
    if not candidate.is_file():
        raise DataError(f"bundled data: no file '{name}'; available: {', '.join(names())}")
    return candidate


def names() -> list[str]:
    """Names of the bundled data files."""
    root = resources.files(__name__)
    return sorted(p.name for p in root.iterdir() if p.name.endswith((".json", ".csv")))


def load_model(name: str):
    """A bundled reference model as a python-control system, e.g. ``load_model("thesis-g2r")``."""
    from ilcbase.artifacts import read_system

    return read_system(path(name if name.endswith(".json") else f"{name}.json"), kind="model")
