"""Multi-channel experiment records: one set-point, command and output column per channel.

A closed loop with p outputs under a controller with m outputs is recorded as a CSV file with
the columns ``t,r1..rp,u1..um,y1..yp`` (e.g. ``t,r1,r2,u1,u2,y1,y2`` for the 2-DOF arm, one
column of each kind per joint) and the JSON sidecar of :mod:`sysid.record` beside it: ``dt``,
``units`` (one unit per kind of column: r and y in the output's unit, u in volts),
``controller`` (a list with one controller record per channel), ``operating_point`` (the
output ``y`` and command ``u`` about which the experiment was run, default zero) and
``source``. A SISO record (``t,r,u,y``) reads as a one-channel record.

Reading and validation reuse the SISO reader's helpers, so every error names the experiment,
the column and the rows the same way.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ilcbase.artifacts import atomic_write, jsonable
from ilcbase.errors import DataError

from .record import (
    RECORD_SCHEMA, UNITS, Record, _check_time, _format, _parse_float, _read_sidecar, _rows, sidecar_path,
)

__all__ = ["MimoRecord", "mimo_columns", "read_mimo_record", "write_mimo_record"]

KINDS = ("r", "u", "y")
_CHANNEL = re.compile(r"^([ruy])([1-9][0-9]*)$")


def mimo_columns(outputs: int, inputs: int | None = None) -> tuple[str, ...]:
    """Column names ``t, r1..rp, u1..um, y1..yp`` of a record with p outputs and m inputs (default m = p)."""
    inputs = outputs if inputs is None else inputs
    return ("t", *(f"r{i}" for i in range(1, outputs + 1)), *(f"u{i}" for i in range(1, inputs + 1)),
            *(f"y{i}" for i in range(1, outputs + 1)))


@dataclass(frozen=True, eq=False)
class MimoRecord:
    """One closed-loop experiment with several channels, sampled uniformly.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time (s).
    r, y : ndarray, shape (n, p)
        Set-points and measured outputs, one column per output (deg for the arm's joints).
    u : ndarray, shape (n, m)
        Controller outputs as the DAC applied them (V), one column per input.
    dt : float
        Sample time (s).
    metadata : dict
        Sidecar content (module docstring); read-only arrays, plain dict.
    name : str
        File name or label used in error messages.
    """

    t: np.ndarray
    r: np.ndarray
    u: np.ndarray
    y: np.ndarray
    dt: float
    metadata: dict = field(default_factory=dict)
    name: str = "record"

    def __post_init__(self):
        arrays = {kind: _as_matrix(getattr(self, kind), self.name, kind) for kind in KINDS}
        if arrays["r"].shape[1] != arrays["y"].shape[1]:
            raise DataError(f"experiment '{self.name}': {arrays['r'].shape[1]} set-point columns but "
                            f"{arrays['y'].shape[1]} output columns; expected one set-point per output")
        columns = {"t": np.asarray(self.t, dtype=float).ravel()}
        for kind, matrix in arrays.items():
            columns.update({f"{kind}{j + 1}": matrix[:, j] for j in range(matrix.shape[1])})
        dt = _check_columns(self.name, columns)
        if not math.isclose(self.dt, dt, rel_tol=1e-3):
            raise DataError(f"experiment '{self.name}': dt {self.dt!r} does not match the time column's step "
                            f"{dt:.6g}; expected them equal")
        for kind, matrix in (("t", columns["t"]), *arrays.items()):
            matrix = np.array(matrix, dtype=float)
            matrix.setflags(write=False)
            object.__setattr__(self, kind, matrix)
        object.__setattr__(self, "dt", float(self.dt))
        object.__setattr__(self, "metadata", dict(self.metadata))

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def outputs(self) -> int:
        """Number of outputs p (= number of set-points)."""
        return int(self.y.shape[1])

    @property
    def inputs(self) -> int:
        """Number of controller outputs m."""
        return int(self.u.shape[1])

    @property
    def columns(self) -> tuple[str, ...]:
        return mimo_columns(self.outputs, self.inputs)

    def operating_point(self) -> tuple[np.ndarray, np.ndarray]:
        """(y0, u0): the output and command about which the experiment was run (sidecar
        ``operating_point``; zeros when absent). Linear models relate deviations from it."""
        point = self.metadata.get("operating_point") or {}
        y0 = _offset(point.get("y"), self.outputs, self.name, "y")
        u0 = _offset(point.get("u"), self.inputs, self.name, "u")
        return y0, u0

    def channel(self, j: int) -> Record:
        """Channel ``j`` (1-based) as a SISO :class:`~sysid.record.Record` (r_j, u_j, y_j).

        Its sidecar fields are this record's, with ``controller`` the channel's own entry and
        ``channel`` set to j, so the SISO stages run on one joint of a multi-joint record.
        """
        if not (isinstance(j, (int, np.integer)) and 1 <= j <= min(self.outputs, self.inputs)):
            raise DataError(f"experiment '{self.name}': channel {j!r}; expected 1..{min(self.outputs, self.inputs)}")
        meta = {k: v for k, v in self.metadata.items() if k not in ("controller", "operating_point")}
        controllers = self.metadata.get("controller")
        if isinstance(controllers, list) and len(controllers) >= j:
            meta["controller"] = controllers[j - 1]
        meta["channel"] = int(j)
        return Record(t=self.t, r=self.r[:, j - 1], u=self.u[:, j - 1], y=self.y[:, j - 1], dt=self.dt,
                      metadata=meta, name=f"{self.name}[{j}]")

    def to_dict(self) -> dict[str, Any]:
        """JSON form; :meth:`from_dict` inverts it exactly."""
        return {"name": self.name, "dt": self.dt, "metadata": jsonable(self.metadata), "t": self.t.tolist(),
                **{kind: getattr(self, kind).tolist() for kind in KINDS}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "MimoRecord":
        return cls(**{k: np.asarray(data[k], float) for k in ("t", *KINDS)}, dt=data["dt"],
                   metadata=dict(data.get("metadata", {})), name=data.get("name", "record"))


def read_mimo_record(path: str | os.PathLike) -> MimoRecord:
    """Read a multi-channel record from CSV (``t,r1..,u1..,y1..``) and its JSON sidecar.

    A SISO CSV with the columns ``t,r,u,y`` reads as one channel. Columns may come in any
    order; other columns are ignored.

    Raises
    ------
    DataError
        Missing file, a missing or non-consecutive channel column, a non-numeric or
        non-finite sample, non-increasing or non-uniform time; the message names file,
        column and rows.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"experiment '{path}': file not found")
    if path.suffix.lower() != ".csv":
        raise DataError(f"experiment '{path}': unknown suffix '{path.suffix}'; expected .csv for a "
                        "multi-channel record")
    lines = path.read_text(encoding="utf-8").splitlines()
    if not lines:
        raise DataError(f"experiment '{path.name}': empty file; expected a header t,r1,..,u1,..,y1,..")
    header = [h.strip() for h in lines[0].split(",")]
    names = _channel_columns(path.name, header)
    data = _parse_rows(path.name, header, [line.split(",") for line in lines[1:] if line.strip()], names)
    metadata = _read_sidecar(path)
    columns = dict(zip(names, data.T))
    dt = metadata.get("dt")
    if dt is None:
        dt = _check_columns(path.name, columns)
    r, u, y = (np.column_stack([columns[c] for c in names if c[0] == kind]) for kind in KINDS)
    return MimoRecord(t=columns["t"], r=r, u=u, y=y, dt=float(dt), metadata=metadata, name=path.name)


def write_mimo_record(path: str | os.PathLike, record: MimoRecord, *,
                      formats: Mapping[str, str] | None = None) -> Path:
    """Write ``record`` as CSV plus JSON sidecar, atomically and deterministically.

    ``formats`` gives a Python format spec per kind of column (``"t"``, ``"r"``, ``"u"``,
    ``"y"``, e.g. ``{"y": ".4f"}``) or per column (``"y2"``); columns without one are written
    with ``repr`` (shortest exact round trip). No timestamp or version is stored, so the same
    record always gives the same bytes.
    """
    path = Path(path)
    formats = dict(formats or {})
    names = record.columns
    series = {"t": record.t}
    for kind in KINDS:
        matrix = getattr(record, kind)
        series.update({f"{kind}{j + 1}": matrix[:, j] for j in range(matrix.shape[1])})
    cells = [[_format(v, formats.get(c, formats.get(c[0]))) for v in series[c]] for c in names]
    lines = [",".join(names), *(",".join(row) for row in zip(*cells))]
    sidecar = {"kind": "record", "schema": RECORD_SCHEMA, "dt": record.dt, "columns": list(names),
               **jsonable(record.metadata)}
    sidecar.setdefault("units", dict(UNITS))
    with atomic_write(path) as handle:
        handle.write("\n".join(lines) + "\n")
    with atomic_write(sidecar_path(path)) as handle:
        handle.write(json.dumps(sidecar, indent=1, sort_keys=True) + "\n")
    return path


def _as_matrix(values, name: str, kind: str) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2 or array.shape[1] < 1:
        raise DataError(f"experiment '{name}': '{kind}' has shape {array.shape}; expected (samples, channels)")
    return array


def _offset(values, size: int, name: str, kind: str) -> np.ndarray:
    if values is None:
        return np.zeros(size)
    array = np.asarray(values, dtype=float).ravel()
    if array.size != size or not np.all(np.isfinite(array)):
        raise DataError(f"experiment '{name}': sidecar field 'operating_point.{kind}' is {values!r}; expected "
                        f"{size} finite values, one per '{kind}' column")
    return array


def _channel_columns(name: str, header: list[str]) -> list[str]:
    """The record's columns in canonical order (t, r.., u.., y..), checked for completeness."""
    if "t" not in header:
        raise DataError(f"experiment '{name}': no column 't'; the header has {', '.join(header)}")
    if all(c in header for c in KINDS) and not any(_CHANNEL.match(h) for h in header):
        return ["t", *KINDS]  # a SISO record: one channel
    found = {kind: sorted(int(m.group(2)) for h in header if (m := _CHANNEL.match(h)) and m.group(1) == kind)
             for kind in KINDS}
    p = max(found["y"] + found["r"], default=0)
    m = max(found["u"], default=0)
    missing = [f"{kind}{j}" for kind, count in (("r", p), ("u", m), ("y", p)) for j in range(1, count + 1)
               if j not in found[kind]]
    if p == 0 or m == 0 or missing:
        expected = "t, r1..rp, u1..um, y1..yp (one r and one y column per output, one u per input)"
        what = f"no column {', '.join(repr(c) for c in missing)}" if missing else "no channel columns"
        raise DataError(f"experiment '{name}': {what}; the header has {', '.join(header)}; expected columns "
                        f"{expected}")
    return list(mimo_columns(p, m))


def _parse_rows(name: str, header: list[str], rows: list[list[str]], names: list[str]) -> np.ndarray:
    index = [header.index(c) for c in names]
    data = np.empty((len(rows), len(names)))
    for k, fields in enumerate(rows, start=1):
        if len(fields) != len(header):
            raise DataError(f"experiment '{name}': row {k} has {len(fields)} fields; expected {len(header)} "
                            f"({', '.join(header)}); the columns differ in length")
        for j, (column, i) in enumerate(zip(names, index)):
            data[k - 1, j] = _parse_float(fields[i], name, column, k)
    return data


def _check_columns(name: str, columns: Mapping[str, np.ndarray]) -> float:
    """Validate the columns of one experiment (equal lengths, finite, uniform time); its sample time."""
    lengths = {c: np.size(v) for c, v in columns.items()}
    if len(set(lengths.values())) != 1:
        detail = ", ".join(f"'{c}' {n}" for c, n in lengths.items())
        raise DataError(f"experiment '{name}': columns differ in length ({detail} samples); expected equal lengths")
    n = lengths["t"]
    if n < 2:
        raise DataError(f"experiment '{name}': {n} samples; expected at least 2")
    for c, values in columns.items():
        values = np.asarray(values, dtype=float)
        bad = ~np.isfinite(values)
        if bad.any():
            kind = "NaN" if np.isnan(values[bad][0]) else "inf"
            raise DataError(f"experiment '{name}': column '{c}' has {kind} at {_rows(bad)}; expected finite samples")
    return _check_time(name, np.asarray(columns["t"], dtype=float))
