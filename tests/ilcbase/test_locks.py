import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import ilcbase

from ilcbase.errors import LockError
from ilcbase.locks import CASE_LOCK_NAME, artifact_lock, case_lock

# A child process that takes the case lock of argv[1], says so, and sleeps until killed. It
# loads ilcbase.locks without the package's __init__ (which imports python-control: seconds
# per child on a loaded machine); the lock code is the same.
HOLDER = textwrap.dedent(f"""
    import sys, time, types
    package = types.ModuleType("ilcbase")
    package.__path__ = [{str(Path(ilcbase.__file__).parent)!r}]
    sys.modules["ilcbase"] = package
    from ilcbase.locks import case_lock
    with case_lock(sys.argv[1]):
        print("locked", flush=True)
        time.sleep(60)
""")


def _holder(directory):
    proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(directory)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "locked"
    return proc


def test_a_second_process_is_refused_with_the_holder_named(tmp_path):
    proc = _holder(tmp_path)
    try:
        with pytest.raises(LockError, match=rf"case directory '{tmp_path}' is in use by pid {proc.pid} on host"):
            with case_lock(tmp_path, wait=0):
                pass
        started = time.monotonic()
        with pytest.raises(LockError, match="pass --wait SECONDS"):
            with case_lock(tmp_path, wait=0.5):
                pass
        assert time.monotonic() - started >= 0.5   # it waited, bounded
    finally:
        proc.kill()
        proc.wait()


def test_the_lock_of_a_killed_process_is_free_at_once(tmp_path):
    proc = _holder(tmp_path)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    # the lock file is still there (SIGKILL ran no cleanup) but holds no lock: taken over
    assert (tmp_path / CASE_LOCK_NAME).exists()
    with case_lock(tmp_path, wait=0):
        assert f"pid {os.getpid()}" in (tmp_path / CASE_LOCK_NAME).read_text()
    assert not (tmp_path / CASE_LOCK_NAME).exists()   # removed on release


def test_locks_are_reentrant_within_a_process_and_leave_no_file(tmp_path):
    with case_lock(tmp_path):
        with case_lock(tmp_path, wait=0):
            pass
        assert (tmp_path / CASE_LOCK_NAME).exists()
    target = tmp_path / "a.json"
    with artifact_lock(target):
        assert (tmp_path / ".a.json.lock").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_waiting_process_gets_the_lock_when_the_holder_exits(tmp_path):
    proc = _holder(tmp_path)
    try:
        subprocess.Popen(["sh", "-c", f"sleep 0.3; kill {proc.pid}"])
        with case_lock(tmp_path, wait=20):
            pass
    finally:
        proc.kill()
        proc.wait()


def test_an_unwritable_directory_names_the_directory(tmp_path):
    missing = tmp_path / "not" / "there"
    with pytest.raises(FileNotFoundError) as info:
        with case_lock(missing):
            pass
    assert info.value.filename == str(missing)
