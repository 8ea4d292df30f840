"""Export of a controller for a real-time target, with the learning law beside it.

A continuous controller is discretized by the bilinear (Tustin) transform, optionally
prewarped so that the discrete response equals the continuous one exactly at one frequency
(Franklin, Powell & Workman, *Digital Control of Dynamic Systems*, 3rd ed., sec. 6.3.2):

    s = c (z - 1) / (z + 1),   c = 2 / T,  or  c = w_p / tan(w_p T / 2) with prewarp w_p.

A controller designed discrete (``design_rilc(..., dt=T)``) is exported as designed, at its own
sample time only: a second discretization would no longer be the controller that was
validated. The discrete controller is kept as a state-space model, as second-order sections
(the form to run: direct form II transposed, robust to coefficient rounding) and as a
difference equation ``sum a_k u[n-k] = sum b_k e[n-k]`` (the form to read).

The learning law V_{k+1} = W1 (V_k + U_k) runs between trials on the stored trial. W1 is
discretized by Tustin (plain, c = 2/T) and applied causally from rest, sample by sample over
the trial buffer. Non-causal (zero-phase) filtering would be possible there, but it is not
used: forward-backward filtering squares |W1| (above 1 for gains such as 4/(0.1 s + 1)) and
removes its phase, so the trials would no longer converge to the limit (5.2) the design
was judged by, and a digital design's robust performance curve |W1 S| + |W2 T| on the unit
circle, which bounds the contraction |W1 S_G| of every admissible plant, is computed with
exactly this Tustin W1. Files: a JSON artifact (kind "export"), a MATLAB ``.mat`` file, and C
code (:mod:`robust.ccode`) with one step function for the controller and one trial
function for the learning law. Every form is checked against the state-space model and
the result stores the checks.

A MIMO controller (e.g. :func:`robust.mimo_rilc`'s, designed discrete) is exported as its
state space (:class:`MimoController`): JSON and ``.mat`` hold A, B, C, D and dt, the C step
function runs the state-space difference equation on m inputs and p outputs. Sections and a
difference equation are SISO forms and are not made for it; the learning law stays SISO,
applied to each joint's trial.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np
import scipy.io
import scipy.linalg
import scipy.signal

from ilcbase.artifacts import (
    atomic_write,
    decode_array,
    decode_system,
    encode_array,
    encode_system,
    read_artifact,
    write_artifact,
)
from ilcbase.errors import ArtifactError, ConfigError, DesignError, ModelError
from ilcbase.lti import as_statespace, check_siso, freqresp, is_continuous, sample_time
from ilcbase.lti import poles as system_poles

from . import ccode
from .bilinear import tustin
from .sampled import DigitalLoop
from .weights import check_weight

__all__ = [
    "DiscreteController",
    "MimoController",
    "LearningLaw",
    "discretize",
    "mimo_controller",
    "c2d",
    "learning_law",
    "sos_statespace",
    "export_controller",
    "read_export",
    "read_learning",
    "read_checks",
    "read_mat",
    "check_formats",
    "FORMATS",
]

FORMATS = ("json", "mat", "c")
# Fraction of the Nyquist frequency below which the discrete response is compared to the
# continuous one (Tustin's frequency warping grows towards Nyquist).
_CHECK_BAND = 0.1
_SOS_RTOL = 1e-8
_CHECK_ARRAYS = ("omega", "sensitivity", "rp")


@dataclass(frozen=True)
class DiscreteController:
    """A controller at a sample time, in every form an implementation needs.

    Attributes
    ----------
    continuous : StateSpace or None
        The continuous controller C(s) (input: tracking error, output: control signal), or
        None for a controller designed discrete.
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
    max_deviation_db : float or None
        ``max |20 log10 |C(e^{jwT})| - 20 log10 |C(jw)||`` over ``w <= band``; None for a
        controller designed discrete (nothing continuous to deviate from).
    sos_mismatch : float
        Max difference between the SOS product and the state-space C(z) up to Nyquist,
        relative to the peak of |C(z)| (rounding level when the sections are right).
    source : str
        "tustin" (discretized here) or "discrete design" (exported as designed).
    """

    continuous: control.StateSpace | None
    dt: float
    prewarp: float | None
    system: control.StateSpace
    sos: np.ndarray
    numerator: np.ndarray
    denominator: np.ndarray
    band: float
    max_deviation_db: float | None
    sos_mismatch: float
    source: str = "tustin"

    @property
    def transfer_function(self) -> control.TransferFunction:
        """C(z) as a transfer function in z (from the difference equation)."""
        return control.tf(self.numerator, self.denominator, self.dt)

    @property
    def implementation(self) -> control.StateSpace:
        """The state space the C code runs: the sections' DF2T states (:func:`sos_statespace`)."""
        return sos_statespace(self.sos, self.dt)

    def simulate(self, error) -> np.ndarray:
        """Controller output for an input sequence from zero state, by the sections (DF2T)."""
        return scipy.signal.sosfilt(self.sos, np.asarray(error, dtype=float))

    def to_dict(self) -> dict:
        """JSON-able form; :meth:`from_dict` restores it exactly."""
        continuous = None if self.continuous is None else \
            {"ss": encode_system(self.continuous), "tf": encode_system(control.tf(self.continuous))}
        return {
            "continuous": continuous,
            "dt": self.dt,
            "prewarp": self.prewarp,
            "system": encode_system(self.system),
            "sos": encode_array(self.sos),
            "numerator": encode_array(self.numerator),
            "denominator": encode_array(self.denominator),
            "band": self.band,
            "max_deviation_db": self.max_deviation_db,
            "sos_mismatch": self.sos_mismatch,
            "source": self.source,
        }

    @classmethod
    def from_dict(cls, record: dict) -> "DiscreteController":
        """Inverse of :meth:`to_dict`; other keys of ``record`` (an export payload) are ignored."""
        fields = {f.name: record[f.name] for f in dataclasses.fields(cls) if f.name in record}
        fields["continuous"] = None if record["continuous"] is None else \
            decode_system(record["continuous"]["ss"], "export 'continuous'")
        fields["system"] = decode_system(record["system"], "export 'system'")
        for name in ("sos", "numerator", "denominator"):
            fields[name] = decode_array(record[name])
        return cls(**fields)


@dataclass(frozen=True)
class MimoController:
    """A discrete MIMO controller for a real-time target: its state space (module notes).

    Attributes
    ----------
    system : StateSpace
        K(z), inputs the joints' tracking errors, outputs their commands; sample time ``dt``.
    dt : float
    source : str
        "discrete design" (exported as designed).
    """

    system: control.StateSpace
    dt: float
    source: str = "discrete design"

    @property
    def implementation(self) -> control.StateSpace:
        """The state space the C code runs: ``system`` itself."""
        return self.system

    def simulate(self, error) -> np.ndarray:
        """Outputs (N, p) for inputs (N, m) from zero state, by the recursion of the C code."""
        e = np.asarray(error, dtype=float).reshape(-1, self.system.ninputs)
        A, B, C, D = (np.asarray(M, float) for M in (self.system.A, self.system.B, self.system.C, self.system.D))
        x, out = np.zeros(A.shape[0]), np.empty((e.shape[0], D.shape[0]))
        for k, ek in enumerate(e):
            out[k] = C @ x + D @ ek
            x = A @ x + B @ ek
        return out

    def to_dict(self) -> dict:
        """JSON-able form; :meth:`from_dict` restores it exactly."""
        return {"structure": "mimo", "dt": self.dt, "system": encode_system(self.system), "source": self.source}

    @classmethod
    def from_dict(cls, record: dict) -> "MimoController":
        """Inverse of :meth:`to_dict`; other keys of ``record`` (an export payload) are ignored."""
        return cls(system=decode_system(record["system"], "export 'system'"), dt=float(record["dt"]),
                   source=record["source"])


@dataclass(frozen=True)
class LearningLaw:
    """The learning filter W1 of V_{k+1} = W1 (V_k + U_k) discretized for the trial memory.

    Attributes
    ----------
    continuous : StateSpace or TransferFunction
        W1 as designed (continuous).
    dt : float
        Sample time of the stored trials, s.
    system : StateSpace
        W1(z) by plain Tustin, applied causally from rest over each stored trial.
    sos : ndarray, shape (n_sections, 6)
        Its second-order sections (what the C function runs, DF2T).
    numerator, denominator : ndarray
        Difference-equation coefficients in powers of z^-1.
    sos_mismatch : float
        As for :class:`DiscreteController`.
    method : str
        "tustin, causal from rest".
    """

    continuous: control.LTI
    dt: float
    system: control.StateSpace
    sos: np.ndarray
    numerator: np.ndarray
    denominator: np.ndarray
    sos_mismatch: float
    method: str = "tustin, causal from rest"

    @property
    def implementation(self) -> control.StateSpace:
        """The state space the C function runs (:func:`sos_statespace` of ``sos``)."""
        return sos_statespace(self.sos, self.dt)

    def update(self, learned, control_signal) -> np.ndarray:
        """V_{k+1} = W1 (V_k + U_k) over one stored trial, by the sections from rest."""
        total = np.asarray(learned, dtype=float) + np.asarray(control_signal, dtype=float)
        return scipy.signal.sosfilt(self.sos, total)

    def to_dict(self) -> dict:
        return {"continuous": encode_system(self.continuous), "dt": self.dt, "system": encode_system(self.system),
                "sos": encode_array(self.sos), "numerator": encode_array(self.numerator),
                "denominator": encode_array(self.denominator), "sos_mismatch": self.sos_mismatch,
                "method": self.method}

    @classmethod
    def from_dict(cls, record: dict) -> "LearningLaw":
        return cls(continuous=decode_system(record["continuous"], "learning 'continuous'"), dt=float(record["dt"]),
                   system=decode_system(record["system"], "learning 'system'"), sos=decode_array(record["sos"]),
                   numerator=decode_array(record["numerator"]), denominator=decode_array(record["denominator"]),
                   sos_mismatch=float(record["sos_mismatch"]), method=record["method"])


def discretize(controller, dt: float, *, prewarp: float | None = None) -> DiscreteController:
    """The controller at sample time ``dt`` with all its implementation forms.

    Parameters
    ----------
    controller : TransferFunction or StateSpace
        SISO, proper. Continuous: discretized by Tustin. Discrete (designed for the digital
        loop): exported as designed, which requires its own sample time.
    dt : float
        Sample time, s (the thesis rig: 0.004).
    prewarp : float, optional
        Frequency (rad/s, below Nyquist ``pi / dt``) where the discrete response is made to
        equal the continuous one; e.g. the crossover frequency. Not for a discrete controller.

    Returns
    -------
    DiscreteController
    """
    dt = _check_dt(dt)
    C = _check_controller(controller, dt)
    prewarp = _check_prewarp(prewarp, dt)
    if not is_continuous(C) and C.nstates:
        if prewarp is not None:
            raise ConfigError("'prewarp': the controller is already discrete (designed for the digital loop); "
                              "it is exported as designed, with no Tustin map to prewarp")
        return _forms(None, C, dt, None, "discrete design")
    return _forms(C, tustin(C, dt, prewarp=prewarp, name="controller"), dt, prewarp, "tustin")


c2d = discretize


def mimo_controller(controller, dt: float) -> MimoController:
    """A discrete MIMO controller (designed for the digital loop at ``dt``) in its export form.

    Parameters
    ----------
    controller : StateSpace or TransferFunction
        Discrete at ``dt``, more than one input or output (a SISO controller: :func:`discretize`).
    dt : float
    """
    dt = _check_dt(dt)
    K = as_statespace(controller, "controller")
    if K.ninputs == 1 and K.noutputs == 1:
        raise ModelError("'controller' is SISO; export it with robust.discretize (second-order sections)")
    _check_finite(K)
    if K.nstates and is_continuous(K):
        raise ModelError("'controller': a MIMO controller is exported as designed, discrete; got a continuous one: "
                         "design it for the digital loop (robust.mimo_rilc), or map it with robust.tustin first")
    _check_sample_time(K, dt)
    return MimoController(system=control.ss(K.A, K.B, K.C, K.D, dt), dt=dt)


def learning_law(W1, dt: float) -> LearningLaw:
    """W1 by plain Tustin at ``dt``, in the forms the rig runs between trials (see the module notes)."""
    W1 = check_weight(W1, "W1")
    if system_poles(W1).size and not is_continuous(W1):
        raise ModelError(f"'W1': expected the continuous learning filter, got dt={W1.dt}")
    dt = _check_dt(dt)
    system = tustin(W1, dt, name="W1")
    zeros, poles, gain = _discrete_zpk(system, dt)
    sos = scipy.signal.zpk2sos(zeros, poles, gain, pairing="nearest")
    num, den = _difference_equation(sos)
    return LearningLaw(continuous=W1, dt=dt, system=system, sos=sos, numerator=num, denominator=den,
                       sos_mismatch=_sos_mismatch(system, sos))


def sos_statespace(sos, dt: float) -> control.StateSpace:
    """The cascade of DF2T second-order sections as a state space whose states are the sections'
    delay registers ``w[i][0], w[i][1]``, in the order of the C code (:mod:`robust.ccode`).

    Section i maps x_i to y_i = b0 x_i + w0, w0' = b1 x_i - a1 y_i + w1, w1' = b2 x_i - a2 y_i,
    and x_{i+1} = y_i; the recursion of this state space is the C step function's.
    """
    sos = np.atleast_2d(np.asarray(sos, dtype=float))
    n = 2 * sos.shape[0]
    A, B, C, D = np.zeros((n, n)), np.zeros((n, 1)), np.zeros((1, n)), np.ones((1, 1))
    for i, (b0, b1, b2, _, a1, a2) in enumerate(sos):
        # x_i = C x + D e; y_i = b0 x_i + w0
        out_C, out_D = b0 * C, b0 * D
        out_C[0, 2 * i] += 1.0
        rows = slice(2 * i, 2 * i + 2)
        A[rows] = np.array([[b1], [b2]]) @ C - np.array([[a1], [a2]]) @ out_C
        A[2 * i, 2 * i + 1] += 1.0
        B[rows] = np.array([[b1], [b2]]) @ D - np.array([[a1], [a2]]) @ out_D
        C, D = out_C, out_D
    return control.ss(A, B, C, D, dt)


def export_controller(discrete: DiscreteController | MimoController, prefix, formats=FORMATS, *,
                      c_name: str = "ilc_controller",
                      inputs=None, learning: LearningLaw | None = None, checks: dict | None = None,
                      forced: bool = False, record: dict | None = None) -> dict[str, Path]:
    """Write the discrete controller (and the learning law) in the requested formats.

    Every argument is checked, and every text prepared, before the first file is written, so
    an invalid option leaves the previous files as they were.

    Parameters
    ----------
    discrete : DiscreteController or MimoController
        A MIMO controller is written as its state space (module notes).
    prefix : path-like
        A path without suffix: ``out/link2`` gives ``out/link2.json``, ``out/link2.mat``,
        ``out/link2.h`` and ``out/link2.c``.
    formats : str or sequence of str
        Some of "json", "mat", "c".
    c_name : str
        Prefix of the C identifiers.
    inputs : dict, optional
        Name -> path of the input files, recorded in the JSON provenance.
    learning : LearningLaw, optional
        The learning law, written beside the controller (JSON, .mat ``*_w1`` variables, and
        ``<c_name>_learn`` in the C code).
    checks : dict of str to DigitalLoop, optional
        Sampled-data analyses of the controller (e.g. "nominal", "truth"), recorded in the JSON
        (figures) and its ``.npz`` (curves); SISO loops only (a MIMO loop's figures, e.g. its
        largest |z| and mu, go in ``record``).
    forced : bool
        True when the export was written although a check failed (``ilc export --force``).
    record : dict, optional
        Further JSON-able fields of the export payload (e.g. the plant and weights).
    """
    formats = check_formats(formats)
    mimo = isinstance(discrete, MimoController)
    if mimo and checks:
        raise ConfigError("'checks': sampled-data checks (robust.sampled_loop) are SISO; record a MIMO loop's "
                          "figures (largest |z|, mu) in 'record'")
    if (not mimo and discrete.sos_mismatch > _SOS_RTOL) or (learning is not None and learning.sos_mismatch > _SOS_RTOL):
        raise DesignError(
            f"the second-order sections deviate from the state-space controller by "
            f"{discrete.sos_mismatch:.2e} (relative); the controller is too ill-conditioned to export "
            "as sections; reduce its order first"
        )
    prefix = Path(prefix)
    sources = None
    if "c" in formats:
        options = {"name": c_name, "header": prefix.with_suffix(".h").name, "note": _note(discrete),
                   "learning": None if learning is None else learning.sos}
        K = discrete.system
        sources = ccode.mimo_sources(K.A, K.B, K.C, K.D, discrete.dt, **options) if mimo else \
            ccode.c_sources(discrete.sos, discrete.dt, **options)
    payload, arrays = _payload(discrete, learning, checks or {}, forced, record or {})
    written: dict[str, Path] = {}
    if "json" in formats:
        config = {"dt": discrete.dt} if mimo else {"dt": discrete.dt, "prewarp": discrete.prewarp}
        written["json"] = write_artifact(prefix.with_suffix(".json"), "export", payload, arrays=arrays,
                                         inputs=inputs, config=config)
    if "mat" in formats:
        written["mat"] = _write_mat(prefix.with_suffix(".mat"), discrete, learning)
    if sources is not None:
        written.update(ccode.write_sources(prefix, *sources))
    return written


def read_export(path) -> DiscreteController | MimoController:
    """The discrete controller of an export JSON artifact (a :class:`MimoController` for a MIMO one)."""
    artifact = read_artifact(path, "export")
    try:
        if artifact.payload.get("structure") == "mimo":
            return MimoController.from_dict(artifact.payload)
        return DiscreteController.from_dict(artifact.payload)
    except (KeyError, TypeError) as exc:
        raise ArtifactError(f"artifact '{path}': malformed export payload (missing {exc})") from exc


def read_learning(path) -> LearningLaw | None:
    """The learning law of an export JSON artifact (None when it was exported without one)."""
    artifact = read_artifact(path, "export")
    record = artifact.payload.get("learning")
    try:
        return None if record is None else LearningLaw.from_dict(record)
    except (KeyError, TypeError) as exc:
        raise ArtifactError(f"artifact '{path}': malformed learning law (missing {exc})") from exc


def read_checks(path) -> dict[str, DigitalLoop]:
    """The sampled-data analyses recorded in an export JSON artifact, by name."""
    artifact = read_artifact(path, "export")
    checks = {}
    try:
        for name, record in (artifact.payload.get("sampled") or {}).items():
            full = {k: v for k, v in record.items() if k != "stable"}
            for key in _CHECK_ARRAYS:
                stored = artifact.arrays.get(f"{name}_{key}")
                full[key] = None if stored is None else encode_array(stored)
            checks[name] = DigitalLoop.from_dict(full)
    except (KeyError, TypeError) as exc:
        raise ArtifactError(f"artifact '{path}': malformed sampled-data check (missing {exc})") from exc
    return checks


def read_mat(path) -> tuple[control.StateSpace | None, control.StateSpace, np.ndarray]:
    """(continuous controller or None, discrete controller, sections) from an exported ``.mat`` file;
    a MIMO export has no sections (an empty (0, 6) array)."""
    if not Path(path).is_file():
        raise ArtifactError(f"'{path}': file not found")
    data = scipy.io.loadmat(path)
    try:
        dt = float(data["dt"].item())
        Cd = control.ss(data["Ad"], data["Bd"], data["Cd"], data["Dd"], dt)
        Cc = control.ss(data["Ac"], data["Bc"], data["Cc"], data["Dc"]) if "Ac" in data else None
        sos = np.asarray(data["sos"], dtype=float) if "sos" in data or "structure" not in data else np.zeros((0, 6))
        return Cc, Cd, sos
    except KeyError as exc:
        raise ArtifactError(f"'{path}': no variable {exc} in the .mat file; not a toolkit export") from exc


def _forms(C, Cd, dt, prewarp, source) -> DiscreteController:
    zeros, poles, gain = _discrete_zpk(Cd, dt)
    sos = scipy.signal.zpk2sos(zeros, poles, gain, pairing="nearest")
    num, den = _difference_equation(sos)
    band = _CHECK_BAND * math.pi / dt
    return DiscreteController(
        continuous=C, dt=dt, prewarp=prewarp, system=Cd, sos=sos, numerator=num, denominator=den, band=band,
        max_deviation_db=None if C is None else _deviation_db(C, Cd, band), sos_mismatch=_sos_mismatch(Cd, sos),
        source=source,
    )


def _check_controller(controller, dt) -> control.StateSpace:
    C = as_statespace(check_siso(controller, "controller"), "controller")
    _check_finite(C)
    _check_sample_time(C, dt)
    return C


def _check_finite(C) -> None:
    if not np.all(np.isfinite(np.concatenate([C.A.ravel(), C.B.ravel(), C.C.ravel(), C.D.ravel()]))):
        raise ModelError("'controller': state-space matrices contain NaN or infinite entries")


def _check_sample_time(C, dt) -> None:
    if C.nstates and not is_continuous(C) and not math.isclose(sample_time(C), dt, rel_tol=1e-12):
        raise ModelError(
            f"'controller' was designed discrete for dt={C.dt} s and is refused at dt={dt} s: resampling it would "
            f"export a controller nobody validated; export it at dt={C.dt}, or design for {dt} s "
            f"(ilc design --dt {dt})"
        )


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


def check_formats(formats) -> tuple[str, ...]:
    """The export formats of a comma list or sequence, each one of :data:`FORMATS`."""
    formats = tuple(formats.split(",")) if isinstance(formats, str) else tuple(formats)
    unknown = [f for f in formats if f not in FORMATS]
    if unknown or not formats:
        raise ConfigError(f"'format': unknown {unknown or 'empty list'}; expected a comma list of {', '.join(FORMATS)}")
    return formats


def _discrete_zpk(Cd, dt):
    poles = np.linalg.eigvals(Cd.A) if Cd.nstates else np.zeros(0)
    zeros = np.asarray(control.zeros(Cd)) if Cd.nstates else np.zeros(0)
    # Evaluate the gain where neither a pole nor a zero is close (a point on the unit circle).
    z0 = np.exp(1j * 0.37)
    value = freqresp(Cd, [0.37 / dt])[0, 0, 0]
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


def _payload(discrete, learning, checks, forced, record):
    """The export artifact's payload and its .npz arrays (the checks' curves)."""
    payload = {**discrete.to_dict(), **record, "learning": None if learning is None else learning.to_dict(),
               "forced": bool(forced)}
    arrays, sampled = {}, {}
    for name, check in checks.items():
        entry = {k: v for k, v in check.to_dict().items() if k not in _CHECK_ARRAYS}
        entry["stable"] = check.stable
        arrays.update({f"{name}_{key}": getattr(check, key) for key in _CHECK_ARRAYS
                       if getattr(check, key) is not None})
        sampled[name] = entry
    payload["sampled"] = sampled
    return payload, arrays


def _write_mat(path: Path, d: DiscreteController | MimoController, learning: LearningLaw | None) -> Path:
    Cd = d.system
    if isinstance(d, MimoController):
        variables = {"Ad": Cd.A, "Bd": Cd.B, "Cd": Cd.C, "Dd": Cd.D, "dt": d.dt, "structure": "mimo"}
        if learning is not None:
            variables.update({"sos_w1": learning.sos, "num_w1": learning.numerator, "den_w1": learning.denominator})
        with atomic_write(path, "wb") as handle:
            scipy.io.savemat(handle, variables, oned_as="row")
        return path
    variables = {
        "Ad": Cd.A, "Bd": Cd.B, "Cd": Cd.C, "Dd": Cd.D,
        "num_d": d.numerator, "den_d": d.denominator, "sos": d.sos,
        "dt": d.dt, "prewarp": np.nan if d.prewarp is None else d.prewarp,
    }
    if d.continuous is not None:
        Cc = d.continuous
        tf_c = control.tf(Cc)
        variables.update({"Ac": Cc.A, "Bc": Cc.B, "Cc": Cc.C, "Dc": Cc.D,
                          "num_c": np.asarray(tf_c.num[0][0], float), "den_c": np.asarray(tf_c.den[0][0], float)})
    if learning is not None:
        variables.update({"sos_w1": learning.sos, "num_w1": learning.numerator, "den_w1": learning.denominator})
    with atomic_write(path, "wb") as handle:
        scipy.io.savemat(handle, variables, oned_as="row")
    return path


def _note(d: DiscreteController | MimoController) -> str:
    if isinstance(d, MimoController):
        K = d.system
        return (f"designed for the digital loop at dt = {d.dt:.6g} s (exported as designed), {K.noutputs} x "
                f"{K.ninputs}, {K.nstates} states, state-space difference equation")
    if d.source == "discrete design":
        return (f"designed for the digital loop at dt = {d.dt:.6g} s (exported as designed), "
                f"{d.sos.shape[0]} second-order sections")
    warp = "plain Tustin" if d.prewarp is None else f"Tustin prewarped at {d.prewarp:.6g} rad/s"
    return (f"{warp}, dt = {d.dt:.6g} s, {d.sos.shape[0]} second-order sections; "
            f"|C(z)| within {d.max_deviation_db:.3g} dB of |C(s)| up to {d.band:.6g} rad/s")
