"""Shared fixtures: the bundled records and their identification, computed once per session."""

import warnings

import pytest

import ilcdata
from sysid import IdentificationWarning, identify, read_record


@pytest.fixture(scope="session")
def bundled():
    """Read a bundled record pair: bundled("link2") -> (estimation, validation)."""
    cache = {}

    def load(name):
        if name not in cache:
            cache[name] = (read_record(ilcdata.path(f"{name}-square.csv")),
                           read_record(ilcdata.path(f"{name}-varying.csv")))
        return cache[name]

    return load


@pytest.fixture(scope="session")
def identified(bundled):
    """identify() with its defaults (route auto, parsimony, orders 3:15) on a bundled pair, cached.

    The default range is what the acceptance figures are stated for; edge-of-range warnings
    are part of the result (``result.warnings``) and tested on their own.
    """
    cache = {}

    def run(name):
        if name not in cache:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", IdentificationWarning)
                cache[name] = identify(*bundled(name), "3:15")
        return cache[name]

    return run


@pytest.fixture
def shared_file():
    """Path of a file in the shared data directory, or skip with the reason.

    The directory is ``$ILC_SHARED_DIR`` or ``<repo root>/../shared``; its data are never copied
    into the repository.
    """
    import os
    from pathlib import Path

    root = Path(os.environ.get("ILC_SHARED_DIR", Path(__file__).resolve().parents[2].parent / "shared"))

    def find(relative):
        path = root / relative
        if not path.is_file():
            pytest.skip(f"shared data file {path} not found (set ILC_SHARED_DIR to the shared directory)")
        return path

    return find
