"""Structured singular value mu of frequency-response data: upper bound, D-scalings, lower bound.

mu_Delta(M) = 1 / min { sigma_max(Delta) : Delta structured, det(I - M Delta) = 0 }
(Packard & Doyle 1993; Skogestad & Postlethwaite 2005, sec. 8.8). For complex structures

    rho(M Delta*) = lower <= mu(M) <= upper = sigma_max(D_l M D_r^-1)

with Delta* a structured perturbation of unit norm (power iteration, :mod:`robust.mu_lower`)
and D the optimal scalings (:mod:`robust.mu_upper`). The upper bound equals mu when
2 S + F <= 3 (S repeated scalar blocks, F full blocks); there ``lower`` normally meets it.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import control
import numpy as np

from ilcbase.artifacts import decode_array, encode_array
from ilcbase.errors import ConfigError, ModelError
from ilcbase.lti import freqresp

from .blocks import BlockStructure, block_structure
from .mu_lower import mu_lower
from .mu_upper import mu_upper

__all__ = ["MussvResult", "mussv", "structured_singular_value"]

_SEED = 20240601          # fixed seed of the random starts: results are reproducible
_RANDOM_STARTS = 2
_WARN_GAP = 1e-6


@dataclass(frozen=True, eq=False)
class MussvResult:
    """Bounds of mu per frequency, with the scalings and perturbation that prove them.

    Attributes
    ----------
    omega : ndarray or None
        Frequencies (rad/s), shape (n,), when known.
    blocks : list of [r, c]
        The block structure, MATLAB ``blk`` convention.
    upper : ndarray
        sigma_max(D_l M D_r^-1) with the D of ``dscales``: an upper bound of mu, shape (n,).
    lower : ndarray
        rho(M Delta) with the structured, unit-norm ``delta``: a lower bound of mu, shape (n,).
    dual : ndarray
        Certified lower bound on min over D of sigma_max(D_l M D_r^-1): the larger of the
        LMI dual bound (:mod:`robust.mu_upper`) and ``lower``. ``upper`` is optimal over D to
        within ``dscale_gap``.
    dscales : tuple of ndarray
        Per block: positive scalars, shape (n,), for full and scalar blocks; Hermitian
        positive-definite matrices, shape (n, r, r), for repeated scalar blocks. The last
        block is normalized (scalar 1, or determinant 1).
    delta : ndarray
        Structured perturbations, shape (n, sum r, sum c), sigma_max <= 1, achieving ``lower``.
    iterations : ndarray
        Newton iterations of the D-scaling optimization per frequency.
    rtol : float
        Requested relative optimality of the upper bound.
    """

    omega: np.ndarray | None
    blocks: list
    upper: np.ndarray
    lower: np.ndarray
    dual: np.ndarray
    dscales: tuple
    delta: np.ndarray
    iterations: np.ndarray
    rtol: float

    @property
    def structure(self) -> BlockStructure:
        return block_structure(self.blocks)

    @property
    def exact(self) -> bool:
        """True when theory says the upper bound is mu (2 S + F <= 3)."""
        return self.structure.exact

    @property
    def gap(self) -> np.ndarray:
        """1 - lower/upper per frequency (0 where mu = 0)."""
        return _relative_gap(self.lower, self.upper)

    @property
    def dscale_gap(self) -> np.ndarray:
        """1 - dual/upper: proven suboptimality of the D-scaling per frequency."""
        return _relative_gap(self.dual, self.upper)

    @property
    def peak_index(self) -> int:
        return int(np.argmax(self.upper))

    @property
    def peak(self) -> float:
        """Largest upper bound over the frequencies."""
        return float(self.upper[self.peak_index])

    @property
    def peak_frequency(self) -> float | None:
        return None if self.omega is None else float(self.omega[self.peak_index])

    def scaling_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """The block-diagonal D_l (n, sum c, sum c) and D_r (n, sum r, sum r) of ``dscales``."""
        return _scaling_matrices(self.structure, self.dscales)

    def to_dict(self) -> dict:
        """JSON-able form; :meth:`from_dict` restores it exactly."""
        return {
            "omega": None if self.omega is None else encode_array(self.omega),
            "blocks": [list(map(int, b)) for b in self.blocks],
            "upper": encode_array(self.upper),
            "lower": encode_array(self.lower),
            "dual": encode_array(self.dual),
            "dscales": [encode_array(d) for d in self.dscales],
            "delta": encode_array(self.delta),
            "iterations": encode_array(self.iterations.astype(float)),
            "rtol": float(self.rtol),
        }

    @classmethod
    def from_dict(cls, data: dict) -> "MussvResult":
        return cls(
            omega=None if data["omega"] is None else decode_array(data["omega"]),
            blocks=[list(b) for b in data["blocks"]],
            upper=decode_array(data["upper"]),
            lower=decode_array(data["lower"]),
            dual=decode_array(data["dual"]),
            dscales=tuple(decode_array(d) for d in data["dscales"]),
            delta=decode_array(data["delta"]),
            iterations=decode_array(data["iterations"]).astype(int),
            rtol=float(data["rtol"]),
        )

    def plot(self, *, ax=None):
        """Upper and lower bounds of mu per frequency (per frequency index when ``omega`` is None).

        The bounds are magnitudes of no transfer function, so this result has no ``to_frd``; M
        itself is the caller's (an FRD goes into :func:`mussv` as it is).

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw into; default a new figure.

        Returns
        -------
        control.ControlPlot
            ``.axes`` (1 x 1), ``.lines`` (the Line2D drawn), ``.figure``.
        """
        from ilcbase._plotting import Canvas

        canvas = Canvas(ax)
        a = canvas[0, 0]
        x = np.arange(self.upper.size) if self.omega is None else self.omega
        a.plot(x, self.upper, color="C0", linewidth=1.4, label="upper bound sigma(D M D^-1)")
        a.plot(x, self.lower, "--", color="C1", linewidth=1.0, label="lower bound rho(M Delta)")
        a.plot([x[self.peak_index]], [self.peak], "v", color="C3", label=f"peak {self.peak:.4g}")
        if self.omega is not None:
            a.set_xscale("log")
            a.set_xlabel("frequency (rad/s)")
        else:
            a.set_xlabel("frequency index")
        a.set_ylabel("mu")
        return canvas.finish(title=f"structured singular value, blocks {self.blocks}")


def mussv(M, blocks, omega=None, *, rtol: float = 1e-9) -> MussvResult:
    """Structured singular value bounds of M for the block structure ``blocks``.

    Parameters
    ----------
    M : array_like, StateSpace, TransferFunction or FrequencyResponseData
        Frequency-response data of shape (n_freq, p, q) (a single (p, q) matrix is one
        frequency), or a system evaluated at ``omega``.
    blocks : array_like
        Block structure, rows [r, c] in MATLAB's ``blk`` convention (see :mod:`robust.blocks`);
        M must be (sum c) x (sum r).
    omega : array_like, optional
        Frequencies (rad/s); required when M is a system.
    rtol : float, optional
        Relative optimality asked of the D-scaling (default 1e-9).

    Returns
    -------
    MussvResult
        Upper bound with its D-scalings and certificate, lower bound with its perturbation.

    Raises
    ------
    ModelError
        If the block dimensions do not match M, M has non-finite values, or a system comes
        without frequencies.
    """
    data, omega = _frequency_data(M, omega)
    structure = block_structure(blocks)
    structure.check_matrix_shape(data.shape)
    if not (isinstance(rtol, (int, float)) and 0 < rtol <= 1e-2):
        raise ConfigError(f"'rtol' must be in (0, 0.01], got {rtol!r}")
    return _compute(data, structure, omega, float(rtol))


structured_singular_value = mussv


def _mussv_rank_one(M: np.ndarray, blocks, omega) -> MussvResult:
    """:func:`mussv` of frequency data built rank one (robust performance's M1, (5.5)), its
    D-scaling started at the closed-form optimum (:func:`robust.mu_upper._start`); the same
    bounds to ``rtol``, in one Newton step."""
    data, omega = _frequency_data(M, omega)
    structure = block_structure(blocks)
    structure.check_matrix_shape(data.shape)
    return _compute(data, structure, omega, 1e-9, rank_one_start=True)


def _frequency_data(M, omega) -> tuple[np.ndarray, np.ndarray | None]:
    if isinstance(M, control.FrequencyResponseData):
        response = M.frdata if hasattr(M, "frdata") else M.fresp
        data, omega = np.moveaxis(np.asarray(response, dtype=complex), -1, 0), np.asarray(M.omega, float)
    elif isinstance(M, control.LTI):
        if omega is None:
            raise ModelError("'M' is a system: pass the frequencies 'omega' at which to evaluate it")
        try:
            omega = np.atleast_1d(np.asarray(omega, dtype=float))
        except (TypeError, ValueError):
            raise ModelError(f"'omega': expected an array of frequencies (rad/s), got {omega!r}") from None
        if omega.ndim != 1 or omega.size == 0 or not np.all(np.isfinite(omega)):
            raise ModelError(f"'omega': expected at least one finite frequency (rad/s) at which to evaluate 'M', "
                             f"got {omega.size} values" + ("" if np.all(np.isfinite(omega)) else " with NaN or inf"))
        data = freqresp(M, omega)
    else:
        data = np.asarray(M, dtype=complex)
        if data.ndim == 2:
            data = data[None]
        if data.ndim != 3:
            raise ModelError(f"'M': expected frequency data of shape (n_freq, p, q) or (p, q), got {data.shape}")
    if data.shape[0] == 0:
        raise ModelError("'M': no frequencies (empty frequency data); expected at least one")
    bad = np.nonzero(~np.all(np.isfinite(data), axis=(1, 2)))[0]
    if bad.size:
        at = "" if omega is None else f" (omega = {np.asarray(omega)[bad[:5]].tolist()})"
        raise ModelError(f"'M': non-finite values at frequency indices {bad[:10].tolist()}{at}; expected finite data")
    if omega is not None:
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        if omega.shape != (data.shape[0],) or not np.all(np.isfinite(omega)):
            raise ModelError(f"'omega': expected {data.shape[0]} finite frequencies, got shape {omega.shape}")
    return data, omega


def _compute(M: np.ndarray, structure: BlockStructure, omega, rtol: float,
             rank_one_start: bool = False) -> MussvResult:
    upper = mu_upper(M, structure, rtol=rtol, rank_one_start=rank_one_start)
    dscales = _block_scalings(structure, upper.Dl)
    Dl, Dr = _scaling_matrices(structure, dscales)
    value = np.linalg.norm(Dl @ M @ np.linalg.inv(Dr), ord=2, axis=(1, 2))
    lower = mu_lower(M, structure, _starts(upper, M.shape), target=value)
    lower_value = np.minimum(lower.value, value)  # equal up to rounding where mu is attained
    result = MussvResult(
        omega=omega, blocks=structure.to_blk(), upper=value, lower=lower_value,
        dual=np.minimum(np.maximum(upper.dual, lower_value), value), dscales=dscales,
        delta=lower.delta, iterations=upper.iterations, rtol=rtol,
    )
    _warn_if_loose(result)
    return result


def _starts(upper, shape) -> list[tuple[np.ndarray, np.ndarray]]:
    """Power-iteration starts: top right singular vectors of the scaled M, mapped back; random pairs."""
    n, _, q = shape
    starts = []
    for k in range(upper.right_vectors.shape[2]):
        v = upper.right_vectors[:, :, k]
        starts.append((np.linalg.solve(upper.Dr, v[..., None])[..., 0], np.einsum("nji,nj->ni", np.conj(upper.Dr), v)))
    rng = np.random.default_rng(_SEED)
    for _ in range(_RANDOM_STARTS):
        b, w = (rng.standard_normal((n, q)) + 1j * rng.standard_normal((n, q)) for _ in range(2))
        starts.append((b, w))
    return starts


def _block_scalings(structure: BlockStructure, Dl: np.ndarray) -> tuple[np.ndarray, ...]:
    scalings = []
    for block, rs in zip(structure.blocks, structure.row_slices):
        D = Dl[:, rs, rs]
        if block.repeated:
            s, V = np.linalg.eigh(np.conj(np.swapaxes(D, 1, 2)) @ D)     # X = D^H D
            scalings.append((V * np.sqrt(np.maximum(s, 0.0))[:, None, :]) @ np.conj(np.swapaxes(V, 1, 2)))
        else:
            scalings.append(np.abs(D[:, 0, 0]))
    return tuple(scalings)


def _scaling_matrices(structure: BlockStructure, dscales) -> tuple[np.ndarray, np.ndarray]:
    n = dscales[0].shape[0]
    p, q = structure.shape
    Dl, Dr = np.zeros((n, p, p), complex), np.zeros((n, q, q), complex)
    for block, d, rs, cs in zip(structure.blocks, dscales, structure.row_slices, structure.col_slices):
        if block.repeated:
            Dl[:, rs, rs] = d
            Dr[:, cs, cs] = d
        else:
            Dl[:, rs, rs] = d[:, None, None] * np.eye(block.cols)
            Dr[:, cs, cs] = d[:, None, None] * np.eye(block.rows)
    return Dl, Dr


def _relative_gap(low: np.ndarray, high: np.ndarray) -> np.ndarray:
    return np.where(high > 0, 1.0 - low / np.where(high > 0, high, 1.0), 0.0)


def _warn_if_loose(result: MussvResult) -> None:
    if not result.exact:
        return
    loose = np.nonzero(result.dscale_gap > _WARN_GAP)[0]
    if loose.size:
        warnings.warn(
            f"mussv: at {loose.size} of {result.upper.size} frequencies the bounds of mu differ by up to "
            f"{result.dscale_gap[loose].max():.2e} relative although the structure {result.blocks} is exact; "
            "the bounds are valid, the upper one may be conservative there (an unattained optimum, "
            "e.g. M block-triangular); refine with a smaller 'rtol' or inspect those frequencies",
            RuntimeWarning, stacklevel=3,
        )
