"""Experiment records: the set-point r, controller output u and measured output y of a closed loop.

A record on disk is a CSV file with the columns ``t,r,u,y`` and a JSON sidecar beside it (same
stem, suffix ``.json``) holding the sample time, units, link, controller and source. MATLAB
``.mat`` files are read too, with the variables named by the user. Every reader funnels into one
validator, :func:`_check_samples`, so an error always names the experiment, the column and the
rows: rows are counted from 1 at the first sample (in a CSV file, the line after the header).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ilcbase.artifacts import atomic_write, jsonable
from ilcbase.errors import DataError

__all__ = ["COLUMNS", "UNITS", "Record", "read_record", "write_record", "sidecar_path"]

COLUMNS = ("t", "r", "u", "y")
UNITS = {"t": "s", "r": "deg", "u": "V", "y": "deg"}
RECORD_SCHEMA = 1
# A sample time is uniform when every step is within this fraction of the median step; loose
# enough for times printed with a few decimals, tight enough to catch one dropped sample.
_DT_RTOL = 1e-3


@dataclass(frozen=True, eq=False)
class Record:
    """One closed-loop experiment sampled uniformly.

    Attributes
    ----------
    t, r, u, y : ndarray, shape (n,)
        Time (s), set-point (deg), controller output (V) and measured output (deg); read-only.
    dt : float
        Sample time (s), equal to the step of ``t``.
    metadata : dict
        Sidecar content: ``units``, ``link``, ``controller`` (e.g. ``{"type": "pd", "kp": 1.5,
        "kd": 0.1, "fc": 30.0, "discretization": "tustin"}``), ``source``.
    name : str
        The file name or label used in error messages.
    """

    t: np.ndarray
    r: np.ndarray
    u: np.ndarray
    y: np.ndarray
    dt: float
    metadata: dict = field(default_factory=dict)
    name: str = "record"

    def __post_init__(self):
        columns = {c: getattr(self, c) for c in COLUMNS}
        dt = _check_samples(self.name, columns)
        if not math.isclose(self.dt, dt, rel_tol=_DT_RTOL):
            raise DataError(
                f"experiment '{self.name}': dt {self.dt!r} does not match the time column's step "
                f"{dt:.6g}; expected them equal"
            )
        for c in COLUMNS:
            array = np.array(columns[c], dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, c, array)
        object.__setattr__(self, "dt", float(self.dt))
        object.__setattr__(self, "metadata", dict(self.metadata))

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    def to_dict(self) -> dict[str, Any]:
        """JSON form; :meth:`from_dict` inverts it exactly."""
        return {"name": self.name, "dt": self.dt, "metadata": jsonable(self.metadata),
                **{c: getattr(self, c).tolist() for c in COLUMNS}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Record":
        return cls(**{c: np.asarray(data[c], float) for c in COLUMNS}, dt=data["dt"],
                   metadata=dict(data.get("metadata", {})), name=data.get("name", "record"))


def sidecar_path(path: str | os.PathLike) -> Path:
    """The JSON sidecar of a CSV record: same directory and stem, suffix ``.json``."""
    return Path(path).with_suffix(".json")


def read_record(path: str | os.PathLike, *, variables: Mapping[str, str] | None = None,
                dt: float | None = None) -> Record:
    """Read an experiment record from CSV (+ JSON sidecar) or a MATLAB ``.mat`` file.

    Parameters
    ----------
    path : path-like
        ``.csv`` with header ``t,r,u,y`` (any column order, extra columns ignored), or ``.mat``.
    variables : mapping, optional
        For ``.mat`` files: the variable holding each column, e.g. ``{"r": "ref", "y": "q2"}``;
        columns not named use their own name. ``t`` may be absent when ``dt`` is given.
    dt : float, optional
        Sample time for a ``.mat`` file without a time variable; if the file (or the CSV's
        sidecar and time column) says otherwise, that is an error, not a silent choice.

    Returns
    -------
    Record

    Raises
    ------
    DataError
        Missing file or column, a non-numeric or non-finite sample, non-increasing or
        non-uniform time, columns of different lengths; the message names file, column and rows.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"experiment '{path}': file not found")
    if path.suffix.lower() == ".mat":
        columns = _read_mat(path, dict(variables or {}), dt)
        metadata: dict = {"units": dict(UNITS), "source": {"file": path.name}}
    elif path.suffix.lower() == ".csv":
        columns = _read_csv(path)
        metadata = _read_sidecar(path)
    else:
        raise DataError(f"experiment '{path}': unknown suffix '{path.suffix}'; expected .csv or .mat")
    recorded = metadata.get("dt")
    if recorded is None:
        recorded = _check_samples(path.name, columns)
    if dt is not None and not math.isclose(float(dt), float(recorded), rel_tol=_DT_RTOL):
        source = "the sidecar's field 'dt'" if "dt" in metadata else "the time variable 't'"
        raise DataError(f"experiment '{path.name}': dt {dt!r} s was given but {source} says {float(recorded):.6g} s; "
                        "expected them equal (drop the dt option, or the time variable)")
    return Record(**columns, dt=float(recorded), metadata=metadata, name=path.name)


def write_record(path: str | os.PathLike, record: Record, *,
                 formats: Mapping[str, str] | None = None) -> Path:
    """Write ``record`` as CSV plus JSON sidecar, atomically and deterministically.

    ``formats`` gives a Python format spec per column (e.g. ``{"t": ".3f", "y": ".4f"}``);
    columns without one are written with ``repr`` (shortest exact round trip). The sidecar
    holds no timestamp or package version, so the same record always gives the same bytes.
    """
    path = Path(path)
    formats = dict(formats or {})
    spec = {c: formats.get(c) for c in COLUMNS}
    lines = [",".join(COLUMNS)]
    cells = [[_format(v, spec[c]) for v in getattr(record, c)] for c in COLUMNS]
    lines += [",".join(row) for row in zip(*cells)]
    sidecar = {"kind": "record", "schema": RECORD_SCHEMA, "dt": record.dt,
               "columns": list(COLUMNS), **jsonable(record.metadata)}
    sidecar.setdefault("units", dict(UNITS))
    with atomic_write(path) as handle:
        handle.write("\n".join(lines) + "\n")
    with atomic_write(sidecar_path(path)) as handle:
        handle.write(json.dumps(sidecar, indent=1, sort_keys=True) + "\n")
    return path


def _format(value: float, spec: str | None) -> str:
    text = repr(float(value)) if spec is None else format(float(value), spec)
    # "-0.000" and "0.000" are the same sample; one spelling keeps files reproducible.
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def _read_text(path: Path, what: str) -> str:
    """The file's text; a UTF-8 byte-order mark (Excel's "CSV UTF-8") is dropped, not read as a name."""
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataError(f"{what} '{path.name}': not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset "
                        f"{exc.start}); expected a file saved as UTF-8 (or plain ASCII)") from None
    except OSError as exc:
        raise DataError(f"{what} '{path.name}': cannot be read ({exc.strerror})") from None


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    lines = _read_text(path, "experiment").splitlines()
    if not lines:
        raise DataError(f"experiment '{path.name}': empty file; expected a header t,r,u,y")
    header = [h.strip() for h in lines[0].split(",")]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise DataError(
            f"experiment '{path.name}': no column {', '.join(repr(c) for c in missing)}; the header "
            f"has {', '.join(header)}; expected columns {', '.join(COLUMNS)}"
        )
    index = {c: header.index(c) for c in COLUMNS}
    rows = [line.split(",") for line in lines[1:] if line.strip()]
    data = np.empty((len(rows), len(COLUMNS)))
    for k, fields in enumerate(rows, start=1):
        if len(fields) != len(header):
            raise DataError(
                f"experiment '{path.name}': row {k} has {len(fields)} fields; expected "
                f"{len(header)} ({', '.join(header)}); the columns differ in length"
            )
        for j, c in enumerate(COLUMNS):
            data[k - 1, j] = _parse_float(fields[index[c]], path.name, c, k)
    return {c: data[:, j] for j, c in enumerate(COLUMNS)}


def _parse_float(text: str, name: str, column: str, row: int) -> float:
    try:
        return float(text)
    except ValueError:
        raise DataError(
            f"experiment '{name}': column '{column}' row {row}: {text.strip()!r} is not a number; "
            "expected a decimal sample"
        ) from None


def _read_sidecar(path: Path) -> dict:
    side = sidecar_path(path)
    if not side.is_file():
        return {"units": dict(UNITS), "source": {"file": path.name}}
    try:
        metadata = json.loads(_read_text(side, "sidecar"))
    except json.JSONDecodeError as exc:
        raise DataError(f"sidecar '{side.name}': not valid JSON ({exc.msg} at line {exc.lineno})") from exc
    if not isinstance(metadata, dict):
        raise DataError(f"sidecar '{side.name}': a JSON {type(metadata).__name__}; expected an object with fields "
                        "such as 'dt' and 'controller'")
    dt = metadata.get("dt")
    if dt is not None and not (isinstance(dt, (int, float)) and dt > 0 and math.isfinite(dt)):
        raise DataError(f"sidecar '{side.name}': field 'dt' is {dt!r}; expected a positive sample time in s")
    return {k: v for k, v in metadata.items() if k not in ("kind", "schema", "columns")}


def _read_mat(path: Path, variables: dict[str, str], dt: float | None) -> dict[str, np.ndarray]:
    import scipy.io

    try:
        content = scipy.io.loadmat(path)
    except (scipy.io.matlab.MatReadError, ValueError, NotImplementedError, OSError) as exc:
        raise DataError(f"experiment '{path.name}': cannot read as MATLAB file ({exc}); "
                        "MATLAB v7.3 files must be saved with -v7") from exc
    available = sorted(k for k in content if not k.startswith("__"))
    columns = {}
    for c in COLUMNS:
        var = variables.get(c, c)
        if var not in content:
            if c == "t" and dt is not None:
                continue
            raise DataError(f"experiment '{path.name}': no variable '{var}' (column '{c}'); the file "
                            f"has {', '.join(available) or 'no variables'}")
        columns[c] = _mat_vector(content[var], path.name, var, c)
    if "t" not in columns:
        if not (dt > 0 and math.isfinite(dt)):
            raise DataError(f"experiment '{path.name}': dt {dt!r}; expected a positive sample time")
        columns["t"] = np.arange(columns["y"].size) * float(dt)
    return {c: columns[c] for c in COLUMNS}


def _mat_vector(value, name: str, var: str, column: str) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype.kind not in "biuf" or array.ndim > 2 or min(array.shape, default=0) > 1:
        raise DataError(f"experiment '{name}': variable '{var}' (column '{column}') is "
                        f"{array.dtype} of shape {array.shape}; expected a real vector")
    return array.astype(float).ravel()


def _check_samples(name: str, columns: Mapping[str, np.ndarray]) -> float:
    """Validate the columns of one experiment and return its sample time."""
    for c in COLUMNS:
        try:
            values = np.asarray(columns[c], dtype=float)
        except (TypeError, ValueError):
            raise DataError(f"experiment '{name}': column '{c}' is not numeric ({type(columns[c]).__name__}); "
                            "expected a 1-D array of samples") from None
        if values.ndim != 1:
            raise DataError(f"experiment '{name}': column '{c}' has shape {values.shape}; expected a 1-D array of "
                            "samples (one column per signal)")
    lengths = {c: np.size(columns[c]) for c in COLUMNS}
    if len(set(lengths.values())) != 1:
        detail = ", ".join(f"'{c}' {n}" for c, n in lengths.items())
        raise DataError(f"experiment '{name}': columns differ in length ({detail} samples); "
                        "expected equal lengths")
    n = lengths["t"]
    if n < 2:
        raise DataError(f"experiment '{name}': {n} samples; expected at least 2")
    for c in COLUMNS:
        values = np.asarray(columns[c], dtype=float)
        bad = ~np.isfinite(values)
        if bad.any():
            kind = "NaN" if np.isnan(values[bad][0]) else "inf"
            raise DataError(f"experiment '{name}': column '{c}' has {kind} at {_rows(bad)}; "
                            "expected finite samples")
    return _check_time(name, np.asarray(columns["t"], dtype=float))


def _check_time(name: str, t: np.ndarray) -> float:
    step = np.diff(t)
    if np.any(step <= 0):
        k = int(np.argmax(step <= 0)) + 1
        raise DataError(f"experiment '{name}': column 't' is not increasing at row {k + 1} "
                        f"(t = {t[k]:.6g} after {t[k - 1]:.6g}); expected strictly increasing time")
    dt = float(np.median(step))
    off = np.abs(step - dt) > _DT_RTOL * dt
    if off.any():
        k = int(np.argmax(off)) + 1
        raise DataError(f"experiment '{name}': column 't' is not uniform: step {step[k - 1]:.6g} s at "
                        f"row {k + 1} differs from the typical step {dt:.6g} s; expected uniform sampling")
    return (t[-1] - t[0]) / (t.size - 1)


def _rows(mask: np.ndarray, limit: int = 3) -> str:
    """'rows 812-815' or 'rows 3, 17-19 and 2 more ranges' for a boolean mask (1-based)."""
    idx = np.flatnonzero(mask) + 1
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.r_[idx[0], idx[breaks + 1]]
    ends = np.r_[idx[breaks], idx[-1]]
    parts = [f"{a}" if a == b else f"{a}-{b}" for a, b in zip(starts, ends)]
    word = "row" if idx.size == 1 else "rows"
    text = ", ".join(parts[:limit])
    return f"{word} {text}" + (f" and {len(parts) - limit} more ranges" if len(parts) > limit else "")
