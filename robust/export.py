"""Export of a continuous SISO controller for a real-time target.

The controller is discretized by the bilinear (Tustin) transform, optionally prewarped so
that the discrete response equals the continuous one exactly at one frequency (Franklin,
Powell & Workman, *Digital Control of Dynamic Systems*, 3rd ed., sec. 6.3.2):

    s = c (z - 1) / (z + 1),   c = 2 / T,  or  c = w_p / tan(w_p T / 2) with prewarp w_p.

The discrete controller is kept as a state-space model, as second-order sections (the form
to run: direct form II transposed, robust to coefficient rounding) and as a difference
equation ``sum a_k u[n-k] = sum b_k e[n-k]`` (the form to read). Files: a JSON artifact
(kind "export"), a MATLAB ``.mat`` file, and C code (:mod:`robust.ccode`). Every form is
checked against the state-space model and the result stores the checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np
import scipy.io
import scipy.linalg
import scipy.signal

from ilcbase.artifacts import atomic_write, decode_array, decode_system, encode_array, encode_system, read_artifact, write_artifact
from ilcbase.errors import ArtifactError, ConfigError, DesignError, ModelError
from ilcbase.lti import as_statespace, check_siso, freqresp, is_continuous

from . import ccode

__all__ = [
    "DiscreteController",
    "discretize",
    "c2d",
    "export_controller",
    "read_export",
    "read_mat",
    "FORMATS",
]

FORMATS = ("json", "mat", "c")
# Fraction of the Nyquist frequency below which the discrete response is compared to the
# continuous one (Tustin's frequency warping grows towards Nyquist).
_CHECK_BAND = 0.1
_SOS_RTOL = 1e-8


@dataclass(frozen=True)
class DiscreteController:
    """A controller discretized for a sample time, in every form an implementation needs.

    Attributes
    ----------
    continuous : StateSpace
        The continuous controller C(s) (input: tracking error, output: control signal).
    dt : float
        Sample time, s.
    prewarp : float or None
        Frequency (rad/s) where the Tustin map was made exact, or None for plain Tustin.
    system : StateSpace
        The discrete controller C(z), sample time ``dt``.
    sos : ndarray, shape (n_sections, 6)
        Second-order sections ``[b0, b1, b2, 1, a1, a2]`` (scipy's convention, the gain in the
        first section); their product is C(z).
    numerator, denominator : ndarray
        Difference-equation coefficients in powers of z^-1, ``denominator[0] = 1``.
    band : float
        Upper end (rad/s) of the band where ``max_deviation_db`` was measured: 0.1 x the
        Nyquist frequency ``pi / dt``.
    max_deviation_db : float
        ``max |20 log10 |C(e^{jwT})| - 20 log10 |C(jw)||`` over ``w <= band``.
    sos_mismatch : float
        Max difference between the SOS product and the state-space C(z) up to Nyquist,
        relative to the peak of |C(z)| (rounding level when the sections are right).
    """

    continuous: control.StateSpace
    dt: float
    prewarp: float | None
    system: control.StateSpace
    sos: np.ndarray
    numerator: np.ndarray
    denominator: np.ndarray
    band: float
    max_deviation_db: float
    sos_mismatch: float

    @property
    def transfer_function(self) -> control.TransferFunction:
        """C(z) as a transfer function in z (from the difference equation)."""
        return control.tf(self.numerator, self.denominator, self.dt)

    def simulate(self, error) -> np.ndarray:
        """Controller output for an input sequence from zero state, by the sections (DF2T)."""
        return scipy.signal.sosfilt(self.sos, np.asarray(error, dtype=float))

    def to_dict(self) -> dict:
        """JSON-able form; :meth:`from_dict` restores it exactly."""
        return {
            "continuous": {"ss": encode_system(self.continuous), "tf": encode_system(control.tf(self.continuous))},
            "dt": self.dt,
            "prewarp": self.prewarp,
            "system": encode_system(self.system),
            "sos": encode_array(self.sos),
            "numerator": encode_array(self.numerator),
            "denominator": encode_array(self.denominator),
            "band": self.band,
            "max_deviation_db": self.max_deviation_db,
            "sos_mismatch": self.sos_mismatch,
        }

    @classmethod
    def from_dict(cls, record: dict) -> "DiscreteController":
        fields = dict(record)
        fields["continuous"] = decode_system(record["continuous"]["ss"], "export 'continuous'")
        fields["system"] = decode_system(record["system"], "export 'system'")
        for name in ("sos", "numerator", "denominator"):
            fields[name] = decode_array(record[name])
        return cls(**fields)


def discretize(controller, dt: float, *, prewarp: float | None = None) -> DiscreteController:
    """Tustin discretization of a continuous SISO controller, with all its implementation forms.

    Parameters
    ----------
    controller : TransferFunction or StateSpace
        Continuous, SISO, proper.
    dt : float
        Sample time, s (the thesis rig: 0.004).
    prewarp : float, optional
        Frequency (rad/s, below Nyquist ``pi / dt``) where the discrete response is made to
        equal the continuous one; e.g. the crossover frequency.

    Returns
    -------
    DiscreteController
    """
    C = _check_controller(controller)
    dt = _check_dt(dt)
    prewarp = _check_prewarp(prewarp, dt)
    Cd = _tustin(C, dt, prewarp)
    zeros, poles, gain = _discrete_zpk(Cd)
    sos = scipy.signal.zpk2sos(zeros, poles, gain, pairing="nearest")
    num, den = _difference_equation(sos)
    band = _CHECK_BAND * math.pi / dt
    return DiscreteController(
        continuous=C, dt=dt, prewarp=prewarp, system=Cd, sos=sos, numerator=num, denominator=den,
        band=band, max_deviation_db=_deviation_db(C, Cd, band), sos_mismatch=_sos_mismatch(Cd, sos),
    )


c2d = discretize


def export_controller(discrete: DiscreteController, prefix, formats=FORMATS, *, c_name: str = "ilc_controller",
                      inputs=None) -> dict[str, Path]:
    """Write the discrete controller in the requested formats; returns ``{format: path}``.

    ``prefix`` is a path without suffix: ``out/link2`` gives ``out/link2.json``,
    ``out/link2.mat``, ``out/link2.h`` and ``out/link2.c``. ``c_name`` prefixes the C
    identifiers. ``inputs`` (name -> path) are recorded in the JSON provenance.
    """
    formats = _check_formats(formats)
    if discrete.sos_mismatch > _SOS_RTOL:
        raise DesignError(
            f"the second-order sections deviate from the state-space controller by "
            f"{discrete.sos_mismatch:.2e} (relative); the controller is too ill-conditioned to export "
            "as sections; reduce its order first"
        )
    prefix = Path(prefix)
    written: dict[str, Path] = {}
    if "json" in formats:
        written["json"] = write_artifact(prefix.with_suffix(".json"), "export", discrete.to_dict(),
                                         inputs=inputs, config={"dt": discrete.dt, "prewarp": discrete.prewarp})
    if "mat" in formats:
        written["mat"] = _write_mat(prefix.with_suffix(".mat"), discrete)
    if "c" in formats:
        written.update(ccode.write_c(prefix, discrete.sos, discrete.dt, name=c_name, note=_note(discrete)))
    return written


def read_export(path) -> DiscreteController:
    """The discrete controller of an export JSON artifact."""
    artifact = read_artifact(path, "export")
    try:
        return DiscreteController.from_dict(artifact.payload)
    except (KeyError, TypeError) as exc:
        raise ArtifactError(f"artifact '{path}': malformed export payload (missing {exc})") from exc


def read_mat(path) -> tuple[control.StateSpace, control.StateSpace, np.ndarray]:
    """(continuous controller, discrete controller, sections) from an exported ``.mat`` file."""
    if not Path(path).is_file():
        raise ArtifactError(f"'{path}': file not found")
    data = scipy.io.loadmat(path)
    try:
        dt = float(data["dt"].item())
        Cc = control.ss(data["Ac"], data["Bc"], data["Cc"], data["Dc"])
        Cd = control.ss(data["Ad"], data["Bd"], data["Cd"], data["Dd"], dt)
        return Cc, Cd, np.asarray(data["sos"], dtype=float)
    except KeyError as exc:
        raise ArtifactError(f"'{path}': no variable {exc} in the .mat file; not a toolkit export") from exc


def _check_controller(controller) -> control.StateSpace:
    C = check_siso(controller, "controller")
    if not is_continuous(C):
        raise ModelError(f"'controller': expected a continuous-time controller, got dt={C.dt}")
    C = as_statespace(C, "controller")
    if not np.all(np.isfinite(np.concatenate([C.A.ravel(), C.B.ravel(), C.C.ravel(), C.D.ravel()]))):
        raise ModelError("'controller': state-space matrices contain NaN or infinite entries")
    return C


def _check_dt(dt) -> float:
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) or not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"'dt': expected a positive sample time in seconds, got {dt!r}")
    return float(dt)


def _check_prewarp(prewarp, dt):
    if prewarp is None:
        return None
    nyquist = math.pi / dt
    if isinstance(prewarp, bool) or not isinstance(prewarp, (int, float, np.floating)) or not (0 < prewarp < nyquist):
        raise ConfigError(
            f"'prewarp': expected a frequency in (0, {nyquist:.6g}) rad/s (below Nyquist for dt={dt}), got {prewarp!r}"
        )
    return float(prewarp)


def _check_formats(formats) -> tuple[str, ...]:
    formats = tuple(formats.split(",")) if isinstance(formats, str) else tuple(formats)
    unknown = [f for f in formats if f not in FORMATS]
    if unknown or not formats:
        raise ConfigError(f"'format': unknown {unknown or 'empty list'}; expected a comma list of {', '.join(FORMATS)}")
    return formats


def _tustin(C, dt, prewarp) -> control.StateSpace:
    """Bilinear map with c = 2/T or w_p / tan(w_p T / 2); exact for rational C."""
    c = 2.0 / dt if prewarp is None else prewarp / math.tan(prewarp * dt / 2.0)
    A, B, Cm, D = (np.asarray(M, dtype=float) for M in (C.A, C.B, C.C, C.D))
    n = A.shape[0]
    if n == 0:
        return control.ss([], [], [], D, dt)
    lu = scipy.linalg.lu_factor(c * np.eye(n) - A)
    Ad = scipy.linalg.lu_solve(lu, c * np.eye(n) + A)
    Bd = math.sqrt(2.0 * c) * scipy.linalg.lu_solve(lu, B)
    Cd = math.sqrt(2.0 * c) * scipy.linalg.lu_solve(lu, Cm.T, trans=1).T
    Dd = D + Cm @ scipy.linalg.lu_solve(lu, B)
    return control.ss(Ad, Bd, Cd, Dd, dt)


def _discrete_zpk(Cd):
    poles = np.linalg.eigvals(Cd.A) if Cd.nstates else np.zeros(0)
    zeros = np.asarray(control.zeros(Cd)) if Cd.nstates else np.zeros(0)
    # Evaluate the gain where neither a pole nor a zero is close (a point on the unit circle).
    z0 = np.exp(1j * 0.37)
    value = freqresp(Cd, [0.37 / Cd.dt])[0, 0, 0]
    factor = np.prod(z0 - zeros) / np.prod(z0 - poles)
    if value == 0 or not np.isfinite(factor) or factor == 0:
        raise DesignError("cannot factor the discrete controller (it is zero or has a pole on the unit circle)")
    return zeros, poles, float(np.real(value / factor))


def _difference_equation(sos):
    num, den = np.array([1.0]), np.array([1.0])
    for section in sos:
        num = np.polymul(num, section[:3])
        den = np.polymul(den, section[3:])
    # An odd order pads its last section with b2 = a2 = 0: drop the padding delay.
    while num.size > 1 and num[-1] == 0.0 and den[-1] == 0.0:
        num, den = num[:-1], den[:-1]
    return num, den


def _deviation_db(C, Cd, band) -> float:
    w = np.logspace(math.log10(band) - 4, math.log10(band), 400)
    cont = np.abs(freqresp(C, w)[:, 0, 0])
    disc = np.abs(freqresp(Cd, w)[:, 0, 0])
    return float(np.max(np.abs(20 * np.log10(disc / cont))))


def _sos_mismatch(Cd, sos) -> float:
    w = np.linspace(1e-3, 1.0, 500) * math.pi / Cd.dt
    ref = freqresp(Cd, w)[:, 0, 0]
    _, h = scipy.signal.sosfreqz(sos, worN=w * Cd.dt)
    return float(np.max(np.abs(h - ref)) / np.max(np.abs(ref)))


def _write_mat(path: Path, d: DiscreteController) -> Path:
    Cc, Cd = d.continuous, d.system
    tf_c = control.tf(Cc)
    variables = {
        "Ac": Cc.A, "Bc": Cc.B, "Cc": Cc.C, "Dc": Cc.D,
        "num_c": np.asarray(tf_c.num[0][0], float), "den_c": np.asarray(tf_c.den[0][0], float),
        "Ad": Cd.A, "Bd": Cd.B, "Cd": Cd.C, "Dd": Cd.D,
        "num_d": d.numerator, "den_d": d.denominator, "sos": d.sos,
        "dt": d.dt, "prewarp": np.nan if d.prewarp is None else d.prewarp,
    }
    with atomic_write(path, "wb") as handle:
        scipy.io.savemat(handle, variables, oned_as="row")
    return path


def _note(d: DiscreteController) -> str:
    warp = "plain Tustin" if d.prewarp is None else f"Tustin prewarped at {d.prewarp:.6g} rad/s"
    return (f"{warp}, dt = {d.dt:.6g} s, {d.sos.shape[0]} second-order sections; "
            f"|C(z)| within {d.max_deviation_db:.3g} dB of |C(s)| up to {d.band:.6g} rad/s")

