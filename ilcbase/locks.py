"""Locks that keep two processes from writing the same files at once.

Two kinds: a case-directory lock (``ilc run``: one run per case directory) and an artifact
lock (held while an artifact's ``.npz`` and JSON are written, so concurrent writers of one
artifact leave a matching pair, the last writer's).

Both are ``flock`` locks on a hidden lock file (``.ilc-run.lock`` in the directory,
``.<name>.lock`` beside an artifact). The kernel releases such a lock when its process
dies, however it dies (SIGKILL included), so a stale lock cannot exist and none has to be
"taken over" by guessing from a pid; the pid, host, command and start time written into the
file only serve the message a waiting process prints. The file is removed on release; a
process that locked a file just removed retries on the new one (inode check), so removal
does not break mutual exclusion. ``fcntl`` is in the standard library; a platform without
it (Windows) gets ``msvcrt`` byte-range locks with the same semantics.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import socket
import sys
import time
from pathlib import Path
from typing import Iterator

from .errors import LockError
from .progress import status

__all__ = ["case_lock", "artifact_lock", "set_wait", "lock_wait", "CASE_LOCK_NAME"]

CASE_LOCK_NAME = ".ilc-run.lock"
_POLL = 0.02                 # seconds between tries while waiting (a lock file open + flock)
_ARTIFACT_WAIT = 60.0        # an artifact lock is held only while two files are written
_state = {"wait": 0.0}
_held: dict[str, int] = {}   # lock files this process holds, with a reentrancy count

try:
    import fcntl

    def _try_lock(fd: int) -> bool:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            return False
except ImportError:  # pragma: no cover - Windows
    import msvcrt

    def _try_lock(fd: int) -> bool:
        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
            return True
        except OSError:
            return False


def set_wait(seconds: float) -> None:
    """How long a second ``ilc run`` waits for a case directory in use (``ilc --wait``)."""
    _state["wait"] = max(0.0, float(seconds))


def lock_wait() -> float:
    return _state["wait"]


@contextlib.contextmanager
def case_lock(directory: str | os.PathLike, *, wait: float | None = None) -> Iterator[Path]:
    """Hold the case directory's lock for the body (reentrant within a process).

    A second process waits up to ``wait`` seconds (default :func:`lock_wait`, 0), printing
    once who holds the lock, then raises :class:`LockError` naming the holder.
    """
    directory = Path(directory)
    with _locked(directory / CASE_LOCK_NAME, f"case directory '{directory}'",
                 lock_wait() if wait is None else wait,
                 "wait for that run to finish, pass --wait SECONDS, or use another --out"):
        yield directory


@contextlib.contextmanager
def artifact_lock(path: str | os.PathLike, *, wait: float = _ARTIFACT_WAIT) -> Iterator[Path]:
    """Hold the lock of one artifact (its JSON and ``.npz``) for the body."""
    path = Path(path)
    with _locked(path.with_name(f".{path.name}.lock"), f"artifact '{path}'", max(wait, lock_wait()),
                 "another command is writing it; retry when it has finished"):
        yield path


@contextlib.contextmanager
def _locked(lock_path: Path, what: str, wait: float, remedy: str) -> Iterator[None]:
    key = os.path.abspath(lock_path)
    if key in _held:
        _held[key] += 1
        try:
            yield
        finally:
            _held[key] -= 1
        return
    fd = _acquire(lock_path, what, wait, remedy)
    _held[key] = 1
    try:
        yield
    finally:
        del _held[key]
        with contextlib.suppress(OSError):
            os.unlink(lock_path)
        os.close(fd)


def _acquire(lock_path: Path, what: str, wait: float, remedy: str) -> int:
    deadline = time.monotonic() + wait
    announced = False
    while True:
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as exc:
            # name what the user asked for, not our hidden lock file
            raise type(exc)(exc.errno, exc.strerror, str(lock_path.parent)) from None
        if _try_lock(fd):
            if _same_file(fd, lock_path):
                _describe_holder(fd)
                return fd
            os.close(fd)          # the holder removed that file on release: lock the new one
            continue
        holder = _holder(lock_path)
        os.close(fd)
        if time.monotonic() >= deadline:
            raise LockError(f"{what} is in use by {holder}; {remedy}")
        if not announced:
            status(f"waiting up to {wait:.0f} s for {what}, in use by {holder}")
            announced = True
        time.sleep(_POLL)


def _same_file(fd: int, path: Path) -> bool:
    try:
        return os.stat(path).st_ino == os.fstat(fd).st_ino
    except FileNotFoundError:
        return False


def _describe_holder(fd: int) -> None:
    started = _dt.datetime.now().isoformat(timespec="seconds")
    text = f"pid {os.getpid()} on host {socket.gethostname()} ({' '.join(sys.argv[:3]) or 'python'}, since {started})"
    os.ftruncate(fd, 0)
    os.lseek(fd, 0, os.SEEK_SET)
    os.write(fd, text.encode("utf-8", "replace"))


def _holder(lock_path: Path) -> str:
    try:
        text = lock_path.read_text(encoding="utf-8", errors="replace").strip()
    except OSError:
        text = ""
    return text or "another process"
