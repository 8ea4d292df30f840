"""Concurrent writers and a writer killed mid-write (issue 12).

The writers are forked from the test process (numpy and the toolkit are already imported, so
a process starts in milliseconds); each opens its own lock files, as separate commands do.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time

import numpy as np

import ilcbase.artifacts as artifacts
from ilcbase.artifacts import read_artifact, write_artifact

WRITERS, TRIES = 3, 20
_FORK = multiprocessing.get_context("fork")


def _writer(index, path, barrier, tries):
    # a different payload and array per writer: a mixed pair would show as a mismatch
    values = np.full(100_000, float(index))
    for attempt in range(tries):
        barrier.wait()
        write_artifact(path, "trials", {"writer": index, "attempt": attempt}, arrays={"e": values + attempt})
        barrier.wait()


def test_three_writers_of_one_artifact_never_leave_a_mixed_pair(tmp_path):
    path = tmp_path / "trials.json"
    barrier = _FORK.Barrier(WRITERS + 1, timeout=60)
    procs = [_FORK.Process(target=_writer, args=(i, path, barrier, TRIES)) for i in range(WRITERS)]
    for p in procs:
        p.start()
    try:
        for attempt in range(TRIES):
            barrier.wait()          # all three start writing together
            barrier.wait()          # all three have finished
            art = read_artifact(path, "trials")   # verifies both hashes: a mixed pair raises
            writer = art.payload["writer"]
            assert art.payload["attempt"] == attempt
            np.testing.assert_array_equal(art.array("e"), np.full(100_000, float(writer + attempt)))
            assert sorted(p.name for p in tmp_path.iterdir()) == ["trials.json", "trials.npz"]
    finally:
        for p in procs:
            p.join(timeout=30)
            if p.is_alive():
                p.kill()
    assert [p.exitcode for p in procs] == [0] * WRITERS


def _slow_writer(path):
    """Write a 1.6 MB artifact on a 'slow disk': fsync stalls, so a signal surely lands while
    the temporary exists (the issue saw temporaries of up to 1.3 MB left behind)."""
    os.fsync = lambda fd: time.sleep(60)      # in the forked child only
    rng = np.random.default_rng(5)
    write_artifact(path, "trials", {}, arrays={"e": rng.standard_normal(200_000)})


def test_a_writer_killed_mid_write_leaves_no_orphan_after_the_next_write(tmp_path, monkeypatch):
    path = tmp_path / "big.json"
    proc = _FORK.Process(target=_slow_writer, args=(path,))
    proc.start()
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob(".*.tmp")) and time.monotonic() < deadline:
        time.sleep(0.001)
    os.kill(proc.pid, signal.SIGKILL)
    proc.join()
    orphans = list(tmp_path.glob(".*.tmp"))
    assert orphans and not path.exists()        # killed mid-write: a temporary, no artifact
    # Temporaries younger than a few seconds are kept (they may be between mkstemp and flock);
    # here the writer is known dead, so the age rule is waived instead of sleeping.
    monkeypatch.setattr(artifacts, "_TEMPORARY_MIN_AGE", 0.0)
    write_artifact(path, "trials", {"rerun": True}, arrays={"e": np.arange(3.0)})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.json", "big.npz"]
    assert read_artifact(path).payload == {"rerun": True}


def test_sigterm_of_the_command_line_removes_its_temporary(tmp_path):
    """ilc turns SIGTERM into an exception, so the atomic writer removes its temporary."""
    from ilccli.main import _catch_sigterm

    path = tmp_path / "big.json"

    def child():
        _catch_sigterm()
        try:
            _slow_writer(path)
        except BaseException:
            os._exit(143)
        os._exit(0)

    proc = _FORK.Process(target=child)
    proc.start()
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob(".*.tmp")) and time.monotonic() < deadline:
        time.sleep(0.001)
    os.kill(proc.pid, signal.SIGTERM)
    proc.join()
    assert proc.exitcode == 143
    assert not list(tmp_path.glob(".*.tmp")) and not path.exists()
