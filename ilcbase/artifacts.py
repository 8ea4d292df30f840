"""Artifacts: the files every stage writes and the next stage reads.

An artifact is one JSON document, plus an optional ``.npz`` file beside it for long arrays::

    {"kind": "plant", "schema": 1,
     "payload": {...},                      # the stage's result, JSON values only
     "arrays": {"file": "plant.npz", "sha256": "...", "names": [...]},   # or null
     "provenance": {"stage": ..., "created": ..., "inputs": {...},
                    "config": {...}, "versions": {...}}}

Writes are atomic: the ``.npz`` and the JSON are both written to temporary files in the
same directory first (a full disk fails there, before anything is replaced), then renamed
onto their names, the ``.npz`` first, so a JSON file on disk always describes complete data.
This happens under the artifact's lock (:mod:`ilcbase.locks`), so concurrent writers of one
artifact leave a matching pair (the last writer's). By convention a stage stores
its main system under ``payload["system"]`` (see :func:`read_system`).

Integrity: the JSON's last field, ``"integrity": {"sha256": ...}``, is the SHA-256 of the
rest of the document in canonical form (sorted keys, no spaces), which includes the
``.npz``'s own hash; :func:`read_artifact` recomputes both and refuses a file that was
modified after it was written. Documents without that field (hand-written models, files of
earlier versions) are read unverified.

A temporary file holds an ``flock`` while it is written; one whose writer died (SIGKILL,
power loss) holds none and is removed by the next write in its directory
(:func:`remove_stale_temporaries`).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import functools
import hashlib
import io
import json
import os
import platform
import re
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, Iterator, Mapping

import control
import numpy as np

from .errors import ArtifactError, ConfigError, ModelError
from .locks import artifact_lock

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: temporaries are not locked, only aged
    fcntl = None

__all__ = [
    "SCHEMA_VERSION",
    "Artifact",
    "atomic_write",
    "sha256_file",
    "document_digest",
    "artifact_files",
    "remove_stale_temporaries",
    "check_output",
    "package_versions",
    "provenance",
    "write_artifact",
    "read_artifact",
    "read_system",
    "encode_array",
    "decode_array",
    "encode_system",
    "decode_system",
    "decode_polynomials",
    "system_order",
    "jsonable",
]

SCHEMA_VERSION = 1
_UMASK = os.umask(0o022)
os.umask(_UMASK)  # read the process umask: mkstemp creates 0600 files, artifacts should not be private
_VERSIONED = ("ilc-toolkit", "numpy", "scipy", "control", "slycot", "cvxpy", "matplotlib")
# mkstemp's names: ".<target>." + 8 characters + ".tmp"
_TEMPORARY = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.tmp$")
_TEMPORARY_MIN_AGE = 5.0   # seconds: a temporary this young may be between mkstemp and flock


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w") -> Iterator[io.IOBase]:
    """Open a temporary file beside ``path``; on success rename it onto ``path``.

    If the body raises (or the process is interrupted), the temporary file is removed and
    ``path`` keeps its previous content, so no reader ever sees a half-written file. The
    temporary is locked while it is written, so :func:`remove_stale_temporaries` can tell
    one of a dead writer from one being written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:   # name the file asked for, not its directory or our temporary
        raise type(exc)(exc.errno, exc.strerror, str(path)) from exc
    try:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX)
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
            os.chmod(tmp, 0o666 & ~_UMASK)
            os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.filename is None:   # ENOSPC from write/fsync names no file
            raise type(exc)(exc.errno, exc.strerror, str(path)) from exc
        raise


def remove_stale_temporaries(directory: str | os.PathLike) -> list[Path]:
    """Remove the temporaries of dead writers in ``directory`` (not recursive); return them.

    A temporary counts as stale when no process holds its lock (its writer died: the kernel
    released the lock) and it is older than a few seconds (a live writer locks it right
    after creating it). Files not named like :func:`atomic_write`'s temporaries are kept.
    """
    directory = Path(directory)
    removed = []
    try:
        entries = list(os.scandir(directory))
    except (FileNotFoundError, NotADirectoryError, PermissionError):
        return removed
    now = time.time()
    for entry in entries:
        if not (_TEMPORARY.match(entry.name) and entry.is_file(follow_symlinks=False)):
            continue
        with contextlib.suppress(OSError):
            if now - entry.stat(follow_symlinks=False).st_mtime < _TEMPORARY_MIN_AGE:
                continue
            if _unlocked(entry.path):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
    return removed


def _unlocked(path: str) -> bool:
    if fcntl is None:  # pragma: no cover - no lock to ask; age alone decides
        return True
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        return False
    finally:
        os.close(fd)


def check_output(path: str | os.PathLike | None, option: str = "-o") -> Path:
    """Validate an output file name before any work is done; return it as a Path.

    Refuses an empty name, an existing directory, a parent that is a file, and a directory
    the process cannot write, each with a :class:`ConfigError` naming ``option`` and the path.
    """
    if path is None or not str(path).strip():
        raise ConfigError(f"{option} '{'' if path is None else path}': expected a file name, e.g. out/result.json")
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{option} '{path}' is a directory; expected a file name, e.g. {path / 'result.json'}")
    parent = next((p for p in (path.parent, *path.parent.parents) if p.exists()), Path("."))
    if not parent.is_dir():
        raise ConfigError(f"{option} '{path}': '{parent}' is a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(f"{option} '{path}': directory '{parent}' is not writable (read-only file system or "
                          "permissions); choose another output")
    return path


def sha256_file(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages that determine a result."""
    return dict(_package_versions())


@functools.lru_cache(maxsize=1)
def _package_versions() -> dict[str, str]:
    # the metadata look-ups cost ~50 ms, and versions do not change within a process
    versions = {"python": platform.python_version()}
    for name in _VERSIONED:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def provenance(
    stage: str,
    *,
    inputs: Mapping[str, str | os.PathLike] | None = None,
    config: Mapping[str, Any] | None = None,
    created: str | None | bool = True,
) -> dict[str, Any]:
    """Provenance record: input hashes, configuration, package versions, timestamp.

    ``created=True`` stamps the current UTC time; ``None`` omits it (for files that must
    regenerate byte for byte); a string is used as given.
    """
    record: dict[str, Any] = {"stage": stage}
    if created is True:
        record["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    elif created:
        record["created"] = created
    record["inputs"] = {
        name: {"path": str(p), "sha256": sha256_file(p)} for name, p in (inputs or {}).items()
    }
    record["config"] = jsonable(dict(config or {}))
    record["versions"] = package_versions()
    return record


@dataclass(frozen=True)
class Artifact:
    """An artifact read back from disk.

    Attributes
    ----------
    kind : str
        What the artifact holds ("plant", "nominal", "controller", ...).
    payload : dict
        The stage's JSON result.
    provenance : dict
        Inputs with their hashes, configuration, versions, timestamp.
    path : Path
        The JSON file.
    arrays : dict of str to ndarray
        Long arrays from the ``.npz`` sidecar (empty when there is none).
    """

    kind: str
    payload: dict
    provenance: dict
    path: Path
    arrays: dict = field(default_factory=dict)

    def array(self, name: str) -> np.ndarray:
        """One array of the sidecar, with an error naming the artifact if it is absent."""
        if name not in self.arrays:
            raise ArtifactError(
                f"artifact '{self.path}': no array '{name}'; it holds {sorted(self.arrays) or 'none'}"
            )
        return self.arrays[name]


def write_artifact(
    path: str | os.PathLike,
    kind: str,
    payload: Mapping[str, Any],
    *,
    arrays: Mapping[str, np.ndarray] | None = None,
    inputs: Mapping[str, str | os.PathLike] | None = None,
    config: Mapping[str, Any] | None = None,
    created: str | None | bool = True,
) -> Path:
    """Write an artifact atomically and return the JSON path.

    Parameters
    ----------
    path : path-like
        The JSON file; arrays go to the same name with suffix ``.npz``.
    kind : str
        What the artifact holds; readers may insist on it.
    payload : mapping
        JSON-able values (numpy scalars and arrays are converted by :func:`jsonable`).
    arrays : mapping of str to ndarray, optional
        Long arrays, stored losslessly in the ``.npz`` sidecar.
    inputs : mapping of str to path, optional
        Files the result was computed from; their SHA-256 is recorded.
    config : mapping, optional
        The configuration the stage ran with.
    created : True, None or str
        Timestamp policy, see :func:`provenance`.
    """
    path = Path(path)
    if path.is_dir() or (arrays and path.with_suffix(".npz").is_dir()):
        raise ArtifactError(f"artifact '{path}': the path (or its .npz) is a directory; expected a file name")
    document: dict[str, Any] = {"kind": kind, "schema": SCHEMA_VERSION, "payload": jsonable(dict(payload))}
    document["arrays"] = None
    record = provenance(kind, inputs=inputs, config=config, created=created)
    files: list[tuple[Path, bytes]] = []
    if arrays:
        npz_path = path.with_suffix(".npz")
        buffer = io.BytesIO()   # hashed as written, not read back: the hash is of our bytes
        _write_npz(buffer, arrays)
        files.append((npz_path, buffer.getvalue()))
        document["arrays"] = {"file": npz_path.name, "sha256": hashlib.sha256(files[0][1]).hexdigest(),
                              "names": sorted(arrays)}
    document["provenance"] = record
    # the digest of the document as it will be read back (tuples as lists, NaN as NaN)
    document["integrity"] = {"sha256": document_digest(json.loads(json.dumps(document)))}
    files.append((path, (json.dumps(document, indent=1, sort_keys=False) + "\n").encode("utf-8")))
    path.parent.mkdir(parents=True, exist_ok=True)
    with artifact_lock(path):
        remove_stale_temporaries(path.parent)
        _replace_together(files)
    return path


# Arrays up to this size are deflated (fast level); longer ones, the recorded signals, are
# stored: measured on the thesis run's arrays, zlib saved 9 % of their size for 15 s of CPU.
_DEFLATE_BELOW = 1 << 20


def _write_npz(buffer: io.BytesIO, arrays: Mapping[str, Any]) -> None:
    """An ``.npz`` that :func:`numpy.load` reads, as :func:`numpy.savez` writes it, with
    short arrays deflated at level 1 and long ones stored."""
    with zipfile.ZipFile(buffer, "w", allowZip64=True) as archive:
        for name, value in arrays.items():
            array = np.asanyarray(value)
            member = io.BytesIO()
            np.lib.format.write_array(member, array, allow_pickle=False)
            # a fixed date: the same arrays give the same bytes (and hash)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            deflate = array.nbytes < _DEFLATE_BELOW
            archive.writestr(info, member.getvalue(), compress_type=zipfile.ZIP_DEFLATED if deflate else zipfile.ZIP_STORED,
                             compresslevel=1 if deflate else None)


def _replace_together(files: list[tuple[Path, bytes]]) -> None:
    """Write every file to a temporary first (a full disk fails here, before anything is
    replaced), then rename them in order (the .npz before the JSON that records its hash)."""
    written: list[tuple[int, str, Path]] = []
    try:
        for path, data in files:
            try:
                fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
            except OSError as exc:
                raise type(exc)(exc.errno, exc.strerror, str(path)) from exc
            written.append((fd, tmp, path))
            if fcntl is not None:
                fcntl.flock(fd, fcntl.LOCK_EX)
            try:
                with open(fd, "wb", closefd=False) as handle:
                    handle.write(data)
                    handle.flush()
                    os.fsync(fd)
            except OSError as exc:
                if exc.filename is None:   # ENOSPC from write/fsync names no file
                    raise type(exc)(exc.errno, exc.strerror, str(path)) from exc
                raise
            os.chmod(tmp, 0o666 & ~_UMASK)
        for _fd, tmp, path in written:
            os.replace(tmp, path)
    except BaseException:
        for _fd, tmp, _path in written:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise
    finally:
        for fd, _tmp, _path in written:
            os.close(fd)


def document_digest(document: Mapping[str, Any]) -> str:
    """SHA-256 of an artifact document without its ``integrity`` field, in canonical JSON."""
    body = {k: v for k, v in document.items() if k != "integrity"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def artifact_files(path: str | os.PathLike) -> list[Path]:
    """The files an artifact consists of: its JSON and, if it has one, its ``.npz``."""
    path = Path(path)
    files = [path]
    try:
        meta = json.loads(path.read_text(encoding="utf-8")).get("arrays")
    except (OSError, ValueError, AttributeError):
        return files
    if isinstance(meta, dict) and isinstance(meta.get("file"), str) and _plain_name(meta["file"]):
        files.append(path.with_name(meta["file"]))
    return files


def read_artifact(path: str | os.PathLike, kind: str | tuple[str, ...] | None = None) -> Artifact:
    """Read an artifact, checking its kind and that neither its JSON nor its ``.npz`` sidecar
    was modified after it was written."""
    path = Path(path)
    if not path.is_file():
        raise ArtifactError(f"artifact '{path}': file not found" if not path.exists()
                            else f"artifact '{path}': not a file")
    try:
        return _read_verified(path, kind)
    except _Modified:
        pass
    # a writer may have been between its two renames: read again while holding its lock
    try:
        with artifact_lock(path):
            return _read_verified(path, kind)
    except _Modified as exc:
        raise ArtifactError(f"artifact '{path}' was modified after it was written: {exc}; "
                            "rerun the command that wrote it") from None
    except OSError:  # a read-only directory: no lock to take, the first reading stands
        raise ArtifactError(f"artifact '{path}' was modified after it was written; "
                            "rerun the command that wrote it") from None


class _Modified(Exception):
    """An artifact's content does not match the hashes recorded when it was written."""


def _read_verified(path: Path, kind) -> Artifact:
    document = _load_document(path)
    wanted = (kind,) if isinstance(kind, str) else kind
    if wanted and document["kind"] not in wanted:
        raise ArtifactError(
            f"artifact '{path}': holds a '{document['kind']}'; expected {' or '.join(repr(k) for k in wanted)}"
        )
    integrity = document.get("integrity")
    if integrity is not None and (not isinstance(integrity, dict) or integrity.get("sha256") != document_digest(document)):
        raise _Modified("its content does not match the sha256 recorded in its 'integrity' field")
    arrays: dict[str, np.ndarray] = {}
    meta = document.get("arrays")
    if meta:
        npz_path = _array_file(path, meta)
        if sha256_file(npz_path) != meta["sha256"]:
            raise _Modified(f"its array file '{npz_path}' does not match the recorded sha256")
        try:
            with np.load(npz_path, allow_pickle=False) as data:
                arrays = {name: data[name] for name in data.files}
        except (ValueError, OSError, EOFError) as exc:
            raise ArtifactError(f"artifact '{path}': array file '{npz_path}' is unreadable ({exc})") from exc
    return Artifact(
        kind=document["kind"],
        payload=document["payload"],
        provenance=document.get("provenance", {}),
        path=path,
        arrays=arrays,
    )


def _load_document(path: Path) -> dict:
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ArtifactError(f"artifact '{path}': not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset "
                            f"{exc.start}); not a toolkit artifact or damaged") from None
    except json.JSONDecodeError as exc:
        raise ArtifactError(f"artifact '{path}': not valid JSON ({exc.msg} at line {exc.lineno})") from exc
    if not isinstance(document, dict) or "kind" not in document or not isinstance(document.get("payload"), dict):
        raise ArtifactError(f"artifact '{path}': missing 'kind' or 'payload'; not a toolkit artifact")
    return document


def _array_file(path: Path, meta) -> Path:
    if not (isinstance(meta, dict) and isinstance(meta.get("file"), str) and isinstance(meta.get("sha256"), str)):
        raise ArtifactError(f"artifact '{path}': field 'arrays' must hold 'file' and 'sha256'")
    if not _plain_name(meta["file"]):
        raise ArtifactError(f"artifact '{path}': arrays.file '{meta['file']}' is not a file name beside the "
                            "artifact; an artifact's array file must be in its own directory")
    npz_path = path.with_name(meta["file"])
    if not npz_path.is_file():
        raise ArtifactError(f"artifact '{path}': its array file '{npz_path}' is missing")
    return npz_path


def _plain_name(name: str) -> bool:
    return name not in ("", ".", "..") and Path(name).name == name and "/" not in name and "\\" not in name


def read_system(path: str | os.PathLike, kind: str | tuple[str, ...] | None = None, key: str = "system"):
    """The main system of an artifact (``payload[key]``) as a python-control object."""
    artifact = read_artifact(path, kind)
    if key not in artifact.payload:
        raise ArtifactError(
            f"artifact '{path}' ({artifact.kind}): no system under '{key}'; "
            f"payload keys are {sorted(artifact.payload)}"
        )
    return decode_system(artifact.payload[key], where=f"artifact '{path}', field '{key}'")


def jsonable(value: Any) -> Any:
    """Convert numpy scalars and arrays, tuples and paths inside ``value`` to JSON values."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return encode_array(value) if np.iscomplexobj(value) else value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, complex):
        return {"real": value.real, "imag": value.imag}
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if _is_lti(value):
        return encode_system(value)
    return value


def _is_lti(value: Any) -> bool:
    # by the class's module first: an isinstance check against control.LTI would load
    # python-control in a command that defers it (ilccli.lazyimport) for a plain value
    return (any(c.__module__.partition(".")[0] == "control" for c in type(value).__mro__)
            and isinstance(value, control.LTI))


def encode_array(array: np.ndarray) -> dict[str, Any]:
    """A lossless JSON form of a real or complex array (Python floats round-trip exactly)."""
    array = np.asarray(array)
    record: dict[str, Any] = {"shape": list(array.shape)}
    if np.iscomplexobj(array):
        record["real"] = array.real.ravel().tolist()
        record["imag"] = array.imag.ravel().tolist()
    else:
        record["data"] = array.astype(float).ravel().tolist()
    return record


def decode_array(record: Mapping[str, Any]) -> np.ndarray:
    """Inverse of :func:`encode_array`."""
    shape = tuple(record["shape"])
    if "data" in record:
        return np.asarray(record["data"], dtype=float).reshape(shape)
    return (np.asarray(record["real"], float) + 1j * np.asarray(record["imag"], float)).reshape(shape)


def encode_system(sys: control.LTI) -> dict[str, Any]:
    """JSON form of a python-control system, keeping its form (tf or ss) and sample time."""
    if isinstance(sys, control.TransferFunction):
        return {
            "form": "tf",
            "num": [[np.asarray(c, float).tolist() for c in row] for row in sys.num],
            "den": [[np.asarray(c, float).tolist() for c in row] for row in sys.den],
            "dt": _encode_dt(sys.dt),
        }
    if isinstance(sys, control.StateSpace):
        return {
            "form": "ss",
            "nstates": int(sys.nstates),
            "ninputs": int(sys.ninputs),
            "noutputs": int(sys.noutputs),
            "A": np.asarray(sys.A, float).tolist(),
            "B": np.asarray(sys.B, float).tolist(),
            "C": np.asarray(sys.C, float).tolist(),
            "D": np.asarray(sys.D, float).tolist(),
            "dt": _encode_dt(sys.dt),
        }
    raise ModelError(f"cannot encode {type(sys).__name__}; expected a TransferFunction or StateSpace")


def decode_system(record: Mapping[str, Any], where: str = "system") -> control.LTI:
    """Inverse of :func:`encode_system`; ``where`` names the source in error messages."""
    if not isinstance(record, Mapping) or record.get("form") not in ("tf", "ss"):
        raise ModelError(f"{where}: expected a system record with form 'tf' or 'ss'")
    dt = record.get("dt", 0)
    try:
        if record["form"] == "tf":
            num = [[np.asarray(c, float) for c in row] for row in record["num"]]
            den = [[np.asarray(c, float) for c in row] for row in record["den"]]
            return control.tf(num, den, dt)
        n, m, p = record["nstates"], record["ninputs"], record["noutputs"]
        return control.ss(
            np.asarray(record["A"], float).reshape(n, n),
            np.asarray(record["B"], float).reshape(n, m),
            np.asarray(record["C"], float).reshape(p, n),
            np.asarray(record["D"], float).reshape(p, m),
            dt,
        )
    except (KeyError, ValueError, TypeError) as exc:
        raise ModelError(f"{where}: malformed {record['form']} record ({exc})") from exc


def decode_polynomials(record: Mapping[str, Any], where: str = "system") -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of a SISO transfer-function record, as :func:`decode_system`
    gives them (``tf.num[0][0]``, ``tf.den[0][0]``: leading zeros removed), without building a
    python-control object: a report that only prints coefficients need not load the library."""
    if not isinstance(record, Mapping) or record.get("form") != "tf":
        raise ModelError(f"{where}: expected a transfer-function record (form 'tf')")
    try:
        (num,), (den,) = record["num"], record["den"]
        (num,), (den,) = num, den
        num, den = np.asarray(num, float).ravel(), np.asarray(den, float).ravel()
    except (KeyError, ValueError, TypeError) as exc:
        raise ModelError(f"{where}: expected a SISO tf record with one numerator and denominator ({exc})") from exc
    if not np.any(den):
        raise ModelError(f"{where}: the denominator is zero")
    return _leading_zeros_removed(num), _leading_zeros_removed(den)


def _leading_zeros_removed(coefficients: np.ndarray) -> np.ndarray:
    nonzero = np.flatnonzero(coefficients)
    return coefficients[nonzero[0]:] if nonzero.size else coefficients[-1:] * 0.0


def system_order(record: Mapping[str, Any], where: str = "system") -> int:
    """The number of poles of a system record (``decode_system(record).poles().size``): the
    states of an ss record, the denominator's degree of a SISO tf; read from the record."""
    if isinstance(record, Mapping) and record.get("form") == "ss" and isinstance(record.get("nstates"), int):
        return record["nstates"]
    if isinstance(record, Mapping) and record.get("form") == "tf" and len(record.get("den", ())) == 1 \
            and len(record["den"][0]) == 1:
        return decode_polynomials(record, where)[1].size - 1
    return int(decode_system(record, where).poles().size)   # MIMO tf: its common denominator


def _encode_dt(dt):
    if dt is None or isinstance(dt, bool):
        return dt
    return float(dt)
