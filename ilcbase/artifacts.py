"""Artifacts: the files every stage writes and the next stage reads.

An artifact is one JSON document, plus an optional ``.npz`` file beside it for long arrays::

    {"kind": "plant", "schema": 1,
     "payload": {...},                      # the stage's result, JSON values only
     "arrays": {"file": "plant.npz", "sha256": "...", "names": [...]},   # or null
     "provenance": {"stage": ..., "created": ..., "inputs": {...},
                    "config": {...}, "versions": {...}}}

Writes are atomic (temporary file in the same directory, then ``os.replace``), and the
``.npz`` is written before the JSON that records its hash, so a JSON file on disk always
describes complete data. By convention a stage stores its main system under
``payload["system"]`` (see :func:`read_system`).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import io
import json
import os
import platform
import tempfile
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, Iterator, Mapping

import control
import numpy as np

from .errors import ArtifactError, ModelError

__all__ = [
    "SCHEMA_VERSION",
    "Artifact",
    "atomic_write",
    "sha256_file",
    "package_versions",
    "provenance",
    "write_artifact",
    "read_artifact",
    "read_system",
    "encode_array",
    "decode_array",
    "encode_system",
    "decode_system",
    "jsonable",
]

SCHEMA_VERSION = 1
_UMASK = os.umask(0o022)
os.umask(_UMASK)  # read the process umask: mkstemp creates 0600 files, artifacts should not be private
_VERSIONED = ("ilc-toolkit", "numpy", "scipy", "control", "slycot", "cvxpy", "matplotlib")


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w") -> Iterator[io.IOBase]:
    """Open a temporary file beside ``path``; on success rename it onto ``path``.

    If the body raises (or the process is interrupted), the temporary file is removed and
    ``path`` keeps its previous content, so no reader ever sees a half-written file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def sha256_file(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages that determine a result."""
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
    document: dict[str, Any] = {"kind": kind, "schema": SCHEMA_VERSION, "payload": jsonable(dict(payload))}
    document["arrays"] = None
    if arrays:
        npz_path = path.with_suffix(".npz")
        with atomic_write(npz_path, "wb") as handle:
            np.savez_compressed(handle, **{k: np.asarray(v) for k, v in arrays.items()})
        document["arrays"] = {
            "file": npz_path.name,
            "sha256": sha256_file(npz_path),
            "names": sorted(arrays),
        }
    document["provenance"] = provenance(kind, inputs=inputs, config=config, created=created)
    text = json.dumps(document, indent=1, sort_keys=False) + "\n"
    with atomic_write(path, "w") as handle:
        handle.write(text)
    return path


def read_artifact(path: str | os.PathLike, kind: str | tuple[str, ...] | None = None) -> Artifact:
    """Read an artifact, checking its kind and the integrity of its ``.npz`` sidecar."""
    path = Path(path)
    if not path.is_file():
        raise ArtifactError(f"artifact '{path}': file not found")
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ArtifactError(f"artifact '{path}': not valid JSON ({exc.msg} at line {exc.lineno})") from exc
    if not isinstance(document, dict) or "kind" not in document or "payload" not in document:
        raise ArtifactError(f"artifact '{path}': missing 'kind' or 'payload'; not a toolkit artifact")
    wanted = (kind,) if isinstance(kind, str) else kind
    if wanted and document["kind"] not in wanted:
        raise ArtifactError(
            f"artifact '{path}': holds a '{document['kind']}'; expected {' or '.join(repr(k) for k in wanted)}"
        )
    arrays: dict[str, np.ndarray] = {}
    meta = document.get("arrays")
    if meta:
        npz_path = path.with_name(meta["file"])
        if not npz_path.is_file():
            raise ArtifactError(f"artifact '{path}': its array file '{npz_path}' is missing")
        if sha256_file(npz_path) != meta["sha256"]:
            raise ArtifactError(
                f"artifact '{path}': array file '{npz_path}' does not match the recorded sha256; "
                "it was changed after the artifact was written"
            )
        with np.load(npz_path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    return Artifact(
        kind=document["kind"],
        payload=document["payload"],
        provenance=document.get("provenance", {}),
        path=path,
        arrays=arrays,
    )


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
    if isinstance(value, control.LTI):
        return encode_system(value)
    return value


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


def _encode_dt(dt):
    if dt is None or isinstance(dt, bool):
        return dt
    return float(dt)
