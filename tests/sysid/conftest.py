"""Shared fixtures: the bundled records and their identification, computed once per session."""

import pytest

import ilcdata
from sysid import identify, read_record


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
    """identify() on a bundled pair with orders 3:15, cached: identified("link1")."""
    cache = {}

    def run(name):
        if name not in cache:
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
