"""Running stages in order, each cached on a hash of what it depends on.

A stage's key hashes its configuration, the bytes of its input files, the keys of the stages
it needs, and the toolkit's own source code. After a stage succeeds, a stamp recording the key
and the SHA-256 of each produced file is written (atomically, last). On the next run a stage
whose key and files are unchanged is skipped and says so; a changed weight changes the key of
the design stage and therefore of every stage after it, not of identification.

An interrupted run (SIGINT, or a stage that raises) leaves the artifacts of finished stages and
their stamps intact; artifacts are written atomically, so no partial file exists, and the next
run resumes at the first stage without a valid stamp. A stamp records the hash of each output
and of its ``.npz`` (a flipped byte in either reruns the stage).

A cached rerun need not read every output again (~80 MB for the thesis case): once a check has
found a file's hash right, the stamp also records the file's identity as the file system sees
it (size, inode, modification and change times in ns), and later checks compare that instead.
Only a file last written at least :data:`_SETTLED` seconds before the check gets an identity,
so that a write after it shows in the times even where the file system keeps them coarsely (a
write within one tick of the previous one could keep them); a change time cannot be set back
(``os.utime`` sets it to now), and a copied or moved case directory falls back to the hash.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import os
import logging
import stat
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, Callable, Mapping

from ilcbase.artifacts import artifact_files, atomic_write, jsonable, remove_stale_temporaries, sha256_file
from ilcbase.errors import ConfigError
from ilcbase.locks import case_lock
from ilcbase.progress import status

__all__ = ["Stage", "StageContext", "StageRun", "run_pipeline", "code_fingerprint"]

_PACKAGES = ("ilcbase", "ilcdata", "sysid", "robust", "ilc", "reports", "ilccli")
_log = logging.getLogger("ilc.pipeline")


@dataclass(frozen=True)
class StageContext:
    """What a stage's action receives.

    Attributes
    ----------
    name : str
        The stage's name, e.g. ``"link2/design"``.
    directory : Path
        Where the stage writes its artifacts (created before the action runs).
    config : Mapping
        The configuration the stage's key was computed from.
    inputs : Mapping[str, Path]
        External input files (bundled records, user files).
    upstream : Mapping[str, Mapping[str, Path]]
        For each needed stage, the files it produced, by name.
    """

    name: str
    directory: Path
    config: Mapping[str, Any]
    inputs: Mapping[str, Path]
    upstream: Mapping[str, Mapping[str, Path]]


@dataclass(frozen=True)
class Stage:
    """One step of the pipeline: ``action(context)`` returns the files it wrote, by name."""

    name: str
    action: Callable[[StageContext], Mapping[str, Path]]
    needs: tuple[str, ...] = ()
    config: Mapping[str, Any] = field(default_factory=dict)
    inputs: Mapping[str, Path] = field(default_factory=dict)


@dataclass(frozen=True)
class StageRun:
    """What happened to one stage: ``status`` is "ran" or "cached"."""

    name: str
    status: str
    seconds: float
    key: str
    outputs: Mapping[str, Path]

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "status": self.status, "seconds": self.seconds, "key": self.key,
                "outputs": {k: str(v) for k, v in self.outputs.items()}}


@functools.cache
def code_fingerprint() -> str:
    """SHA-256 over the toolkit's Python sources, so editing the code invalidates the cache
    (read once per process: a run asks for it for the stages, the checks' mark and the report)."""
    digest = hashlib.sha256(metadata.version("ilc-toolkit").encode())
    for package in _PACKAGES:
        # located, not imported: a cached run need not load the stages' code
        root = Path(importlib.util.find_spec(package).origin).parent
        for source in sorted(root.rglob("*.py")):
            digest.update(str(source.relative_to(root)).encode())
            digest.update(source.read_bytes())
    return digest.hexdigest()


def run_pipeline(stages: list[Stage], out_dir: Path, *, fingerprint: str | None = None,
                 announce: Callable[[str], None] | None = None) -> list[StageRun]:
    """Run ``stages`` in order under ``out_dir``, skipping those whose stamp is current.

    Each stage writes into ``out_dir / stage.name``. ``announce`` receives one status line per
    stage (default: stderr unless quiet). Returns what happened to each stage; stops at the
    first stage that raises, re-raising its exception after logging it.
    """
    out_dir = Path(out_dir)
    fingerprint = fingerprint if fingerprint is not None else code_fingerprint()
    announce = announce or status
    out_dir.mkdir(parents=True, exist_ok=True)
    with case_lock(out_dir):
        _remove_temporaries(out_dir)
        return _run_all(stages, out_dir, fingerprint, announce)


def _remove_temporaries(out_dir: Path) -> None:
    """Temporaries of dead writers anywhere in the case directory (a few dozen files)."""
    for root, _dirs, _files in os.walk(out_dir):
        for removed in remove_stale_temporaries(root):
            _log.info("removed %s, left by a writer that died", removed)


def _run_all(stages, out_dir, fingerprint, announce) -> list[StageRun]:
    keys: dict[str, str] = {}
    outputs: dict[str, Mapping[str, Path]] = {}
    runs: list[StageRun] = []
    for index, stage in enumerate(stages, 1):
        missing = [n for n in stage.needs if n not in keys]
        if missing:
            raise ConfigError(f"stage '{stage.name}' needs {missing}, which do not run before it")
        key = _stage_key(stage, keys, fingerprint)
        keys[stage.name] = key
        directory = out_dir / stage.name
        prefix = f"[{index}/{len(stages)}] {stage.name}"
        cached = _valid_stamp(directory, key)
        if cached is not None:
            outputs[stage.name] = cached
            runs.append(StageRun(stage.name, "cached", 0.0, key, cached))
            announce(f"{prefix}: up to date, not rerun")
            _log.info("%s: cached (key %s)", stage.name, key[:12])
            continue
        announce(f"{prefix}: running")
        _log.info("%s: running (key %s)", stage.name, key[:12])
        run = _run_stage(stage, directory, key, {n: outputs[n] for n in stage.needs})
        outputs[stage.name] = run.outputs
        runs.append(run)
        announce(f"{prefix}: done in {run.seconds:.1f} s")
    return runs


def _run_stage(stage: Stage, directory: Path, key: str, upstream) -> StageRun:
    directory.mkdir(parents=True, exist_ok=True)
    context = StageContext(stage.name, directory, stage.config, dict(stage.inputs), upstream)
    started = time.perf_counter()
    try:
        produced = {name: Path(p) for name, p in stage.action(context).items()}
    except KeyboardInterrupt:
        _log.info("%s: interrupted; earlier stages keep their artifacts", stage.name)
        raise
    except BaseException:
        _log.error("%s: failed; earlier stages keep their artifacts", stage.name, exc_info=True,
                   extra={"console": False})
        raise
    seconds = time.perf_counter() - started
    stamp = {
        "key": key,
        "seconds": seconds,
        # relative to the stage directory (".." for files a stage writes beside it, like the
        # report), so a case directory can be moved or copied and stay valid; each output
        # with its array file, whose bytes the JSON's hash alone does not cover on disk
        "outputs": {name: _stamp_entry(p, directory) for name, p in produced.items()},
    }
    with atomic_write(directory / ".stamp.json") as handle:
        json.dump(stamp, handle, indent=1)
    _log.info("%s: done in %.2f s", stage.name, seconds)
    return StageRun(stage.name, "ran", seconds, key, produced)


def _stamp_entry(path: Path, directory: Path) -> dict[str, Any]:
    files = artifact_files(path)
    entry: dict[str, Any] = {"path": os.path.relpath(path, directory), "sha256": sha256_file(path)}
    entry["companions"] = [{"path": os.path.relpath(f, directory), "sha256": sha256_file(f)} for f in files[1:]]
    return entry


# Seconds since a file's last write after which its identity may stand for its hash (coarse
# file system clocks tick in up to 2 s, FAT's).
_SETTLED = 2.0


def _identity(info: os.stat_result) -> list[int]:
    """Size, inode, modification and change time (ns) of a file: equal while nothing writes it."""
    return [info.st_size, info.st_ino, info.st_mtime_ns, info.st_ctime_ns]


def _unchanged(path: Path, part: dict[str, Any]) -> bool:
    """Whether ``path`` holds what the stamp's ``part`` recorded: the same identity, or else the
    same hash (then ``part`` gets the identity, once the file has settled)."""
    try:
        info = path.stat()
    except OSError:
        return False
    if not stat.S_ISREG(info.st_mode):
        return False
    if part.get("identity") == _identity(info):
        return True
    if sha256_file(path) != part["sha256"]:
        return False
    settled = time.time_ns() - max(info.st_mtime_ns, info.st_ctime_ns) >= _SETTLED * 1e9
    part["identity"] = _identity(info) if settled else None
    return True


def _stage_key(stage: Stage, keys: Mapping[str, str], fingerprint: str) -> str:
    record = {
        "stage": stage.name,
        "config": jsonable(dict(stage.config)),
        "inputs": {name: sha256_file(p) for name, p in sorted(stage.inputs.items())},
        "needs": {name: keys[name] for name in stage.needs},
        "code": fingerprint,
    }
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()


def _valid_stamp(directory: Path, key: str) -> dict[str, Path] | None:
    """The stage's outputs if its stamp has ``key`` and every file still has its hash."""
    try:
        stamp = json.loads((directory / ".stamp.json").read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    if stamp.get("key") != key:
        return None
    files, before = {}, json.dumps(stamp, sort_keys=True)
    try:
        for name, entry in stamp["outputs"].items():
            for part in [entry, *entry["companions"]]:
                if not _unchanged(directory / part["path"], part):
                    return None
            files[name] = directory / entry["path"]
    except (KeyError, TypeError, AttributeError):
        return None   # a stamp of an earlier version or a damaged one: rerun
    if json.dumps(stamp, sort_keys=True) != before:   # identities learned: the next check reads less
        with atomic_write(directory / ".stamp.json") as handle:
            json.dump(stamp, handle, indent=1)
    return files
