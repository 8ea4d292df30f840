"""The virtual rig for a nonlinear, multi-channel plant: the loop of :class:`~sysid.rig.VirtualRig`
around any continuous plant x' = f(x, u), y = h(x).

The loop is the rig's (thesis sec. 3.3, 4.2): every ``dt`` the DSP samples the encoders, runs
the digital controller of every channel and writes the commands to DACs that hold them until
the next sample. Between samples the plant evolves in continuous time; a nonlinear plant has
no exact discretization, so it is integrated by classical Runge-Kutta (RK4) with ``substeps``
fixed steps per held period (1 ms under a 4 ms hold by default, as the adaptive-ILC
simulation of the arm), or by the plant's own faster stepper when it offers one. The
non-idealities are the linear rig's, each off by default and applied to every channel:

- measurement noise, Gaussian, standard deviation ``noise_std`` (output units), seeded;
- encoder quantization to multiples of ``quantum``, applied after the noise;
- DAC saturation at +-``saturation`` (V), applied to the whole command.

Friction is part of the plant model here (the arm's viscous friction is in its dynamics).

The plant starts at rest at its operating point x0, where the constant command u0 holds it
(f(x0, u0) = 0: u0 = 0 for a balanced arm, the gravity torque in volts otherwise); the DACs
apply u0 plus the controllers' outputs. Set-points are absolute (output units), so an
experiment about an operating point is r = h(x0) + excitation. Records carry the operating
point (sidecar ``operating_point``) so that linear models relate deviations from it.

Excitation: square waves on the active channels at frequencies f, 2f, 4f, ... (the odd
harmonics of f 2^k and f 2^l never coincide, so the set-points are uncorrelated at every lag
over a common period), or varying square waves (:func:`~sysid.excitation.varying_square_wave`)
with an independent seed per channel and pulse widths sized by each channel's own settling
time on the rig.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import control
import numpy as np

from ilcbase.artifacts import encode_system
from ilcbase.errors import ConfigError, ModelError

from .controller import PDController
from .excitation import square_wave, varying_square_wave
from .mimo import controller_system
from .mimo_record import MimoRecord
from .record import UNITS

__all__ = ["NonlinearPlant", "NonlinearRig", "SIGNALS"]

SIGNALS = ("square", "varying")
# f(x0, u0) must vanish to this fraction of the state rate one command volt produces, or the
# plant would not be at rest at its operating point.
_EQUILIBRIUM_RTOL = 1e-9


@dataclass(frozen=True)
class NonlinearPlant:
    """A continuous nonlinear plant x' = f(x, u), y = h(x), at rest at an operating point.

    Attributes
    ----------
    dynamics : callable
        f(x, u) -> x' with x of shape (nstates,) and u (ninputs,) as float arrays (V for a
        plant driven by DACs).
    output : callable
        h(x) -> y of shape (noutputs,), in the unit the encoders report (deg for the arm).
    nstates, ninputs, noutputs : int
    x0 : array_like, shape (nstates,)
        Operating point, where each experiment starts at rest.
    u0 : array_like, shape (ninputs,), optional
        Command that holds the plant at x0 (zeros by default); f(x0, u0) must be zero.
    stepper : callable, optional
        A faster integrator: ``stepper(period, substeps)`` returns ``step(x, u) -> x`` that
        advances a tuple of state floats over one held period. Without it the rig integrates
        ``dynamics`` by RK4 itself.
    description : dict
        Facts about the truth recorded in every record's ``source.truth``.
    """

    dynamics: Callable
    output: Callable
    nstates: int
    ninputs: int
    noutputs: int
    x0: Any = None
    u0: Any = None
    stepper: Callable | None = None
    description: dict = field(default_factory=dict)

    def __post_init__(self):
        for name in ("nstates", "ninputs", "noutputs"):
            value = getattr(self, name)
            if not (isinstance(value, (int, np.integer)) and value >= 1):
                raise ConfigError(f"plant '{name}': {value!r}; expected a whole number >= 1")
        if not (callable(self.dynamics) and callable(self.output)):
            raise ConfigError("plant: 'dynamics' and 'output' must be callables f(x, u) and h(x)")
        if self.stepper is not None and not callable(self.stepper):
            raise ConfigError("plant 'stepper': expected a callable stepper(period, substeps) or None")
        for name, size in (("x0", self.nstates), ("u0", self.ninputs)):
            value = np.zeros(size) if getattr(self, name) is None else np.asarray(getattr(self, name), float).ravel()
            if value.size != size or not np.all(np.isfinite(value)):
                raise ConfigError(f"plant '{name}': {getattr(self, name)!r}; expected {size} finite values")
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        self._check_shapes_and_rest()

    def _check_shapes_and_rest(self):
        rate = np.asarray(self.dynamics(self.x0.copy(), self.u0.copy()), float).ravel()
        y = np.asarray(self.output(self.x0.copy()), float).ravel()
        if rate.size != self.nstates or y.size != self.noutputs:
            raise ModelError(f"plant: f(x0, u0) has {rate.size} entries and h(x0) {y.size}; expected "
                             f"{self.nstates} states and {self.noutputs} outputs")
        push = max(float(np.linalg.norm(np.asarray(self.dynamics(self.x0.copy(), self.u0 + e), float) - rate))
                   for e in np.eye(self.ninputs))
        if np.linalg.norm(rate) > _EQUILIBRIUM_RTOL * max(push, 1e-300):
            raise ModelError(f"plant: f(x0, u0) = {np.round(rate, 12).tolist()} is not zero; the plant is not at "
                             "rest at its operating point; expected u0 to hold it (e.g. gravity compensation)")

    @property
    def y0(self) -> np.ndarray:
        """The output at the operating point, h(x0)."""
        return np.asarray(self.output(self.x0.copy()), float).ravel()

    def step_function(self, period: float, substeps: int) -> Callable:
        """``step(x, u) -> x`` over one held period: the plant's stepper, else RK4 on ``dynamics``."""
        if self.stepper is not None:
            return self.stepper(period, substeps)
        return _rk4(self.dynamics, period / substeps, substeps)


def _rk4(f, h, substeps):
    def step(x, u):
        x, u = np.asarray(x, float), np.asarray(u, float)
        for _ in range(substeps):
            k1 = f(x, u)
            k2 = f(x + 0.5 * h * k1, u)
            k3 = f(x + 0.5 * h * k2, u)
            k4 = f(x + h * k3, u)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return x

    return step


@dataclass(frozen=True)
class NonlinearRig:
    """A simulated multi-channel machine under digital control (module docstring).

    Attributes
    ----------
    plant : NonlinearPlant
        The truth.
    controllers : sequence of PDController, or StateSpace / TransferFunction
        One PD controller (4.2) per channel (decentralized control, the thesis's rig), or
        one controller with ``noutputs`` inputs and ``ninputs`` outputs, discrete at ``dt``
        or continuous (then discretized by Tustin).
    dt : float
        Sample time (s); the thesis's rig runs at 4 ms.
    substeps : int
        Integration steps per held period.
    noise_std, quantum, saturation : float
        Non-idealities; 0 (``inf`` for ``saturation``) switches one off.
    seed : int
        Seed of the noise generator.
    description : dict
        Free-form facts recorded in every record's ``source``.
    """

    plant: NonlinearPlant
    controllers: Any
    dt: float = 0.004
    substeps: int = 4
    noise_std: float = 0.0
    quantum: float = 0.0
    saturation: float = math.inf
    seed: int = 0
    description: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.plant, NonlinearPlant):
            raise ConfigError(f"'plant': {type(self.plant).__name__}; expected a NonlinearPlant")
        for name in ("dt", "noise_std", "quantum", "saturation"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value >= 0 and not math.isnan(value)):
                raise ConfigError(f"rig '{name}': {value!r}; expected a number >= 0")
        if not (0 < self.dt < math.inf and self.saturation > 0):
            raise ConfigError(f"rig: dt {self.dt!r} and saturation {self.saturation!r}; expected both positive")
        if not (isinstance(self.substeps, (int, np.integer)) and self.substeps >= 1):
            raise ConfigError(f"rig 'substeps': {self.substeps!r}; expected a whole number >= 1")
        object.__setattr__(self, "controllers", _check_controllers(self.controllers, self.plant))
        self.controller()  # validates the sample time of a discrete controller now, not at run time

    @property
    def channels(self) -> int:
        """Number of controlled outputs (one set-point each)."""
        return self.plant.noutputs

    def settings(self) -> dict[str, Any]:
        """The rig's configuration as JSON values (``saturation`` ``None`` when off)."""
        integrator = "plant stepper" if self.plant.stepper is not None else "rk4"
        return {"dt": self.dt, "noise_std": self.noise_std, "quantum": self.quantum,
                "saturation": None if math.isinf(self.saturation) else self.saturation, "seed": self.seed,
                "plant_integration": f"{integrator}, {self.substeps} steps per period of {self.dt} s"}

    def controller(self) -> control.StateSpace:
        """The digital controller as the DSP runs it: discrete at ``dt``, from error to command."""
        return controller_system(self.controllers, self.dt)

    def controller_record(self) -> Any:
        """The sidecar's ``controller`` field: one PD record per channel, or the system."""
        if isinstance(self.controllers, tuple):
            return [c.to_dict() for c in self.controllers]
        return {"type": "lti", "system": encode_system(self.controller())}

    def run(self, setpoint, *, name: str = "rig", metadata: Mapping[str, Any] | None = None) -> MimoRecord:
        """Run one experiment from rest at the operating point with absolute set-points.

        Parameters
        ----------
        setpoint : array_like, shape (n, channels)
            Set-point of every channel at every sample, in output units.
        name : str
        metadata : mapping, optional
            Sidecar fields to add; dictionaries are merged into the rig's own.

        Returns
        -------
        MimoRecord
            ``u`` is the command the DACs applied (u0 plus the controllers' outputs, after
            saturation), ``y`` the measured outputs.
        """
        r = np.asarray(setpoint, dtype=float)
        if r.ndim == 1 and self.channels == 1:
            r = r[:, None]
        if r.ndim != 2 or r.shape[1] != self.channels or r.shape[0] < 2 or not np.all(np.isfinite(r)):
            raise ConfigError(f"'setpoint': shape {r.shape}; expected (samples >= 2, {self.channels}) finite values")
        u, y = self._simulate(r, self.noise_std)
        plant = self.plant
        meta = {"units": dict(UNITS), "controller": self.controller_record(),
                "operating_point": {"y": plant.y0.tolist(), "u": plant.u0.tolist()},
                "source": {"rig": self.settings(), "truth": dict(plant.description), **dict(self.description)}}
        for key, value in (metadata or {}).items():
            meta[key] = {**meta[key], **value} if isinstance(meta.get(key), dict) and isinstance(value, dict) else value
        return MimoRecord(t=np.arange(r.shape[0]) * self.dt, r=r, u=u, y=y, dt=self.dt, metadata=meta, name=name)

    def settling_time(self, channel: int, swing: float = 2.0, tolerance: float = 0.02, hold: float = 4.0) -> float:
        """Settling time (s) of output ``channel`` (1-based) after a set-point swing on it alone.

        The rig (noise off, every other non-ideality on) first settles at y0 - swing/2 for
        ``hold`` seconds, then the set-point steps to y0 + swing/2; the result is the time
        after which the output stays within ``tolerance * swing`` of where it comes to rest.

        Raises
        ------
        ConfigError
            When the output has not settled within ``hold`` seconds (give a longer hold).
        """
        self._check_channel(channel)
        if not (swing > 0 and 0 < tolerance < 1 and hold > 0):
            raise ConfigError(f"settling_time: swing {swing!r}, tolerance {tolerance!r}, hold {hold!r}; expected "
                              "swing > 0, 0 < tolerance < 1 and hold > 0")
        samples = int(math.ceil(hold / self.dt))
        r = np.tile(self.plant.y0, (2 * samples, 1))
        r[:samples, channel - 1] -= swing / 2.0
        r[samples:, channel - 1] += swing / 2.0
        y = self._simulate(r, 0.0)[1][samples:, channel - 1]
        outside = np.flatnonzero(np.abs(y - y[-1]) > tolerance * swing)
        tail = y[-max(2, samples // 4):]
        if np.ptp(tail) > tolerance * swing:
            raise ConfigError(f"settling_time: output {channel} has not settled within hold = {hold} s after a "
                              f"{swing} swing; expected a longer hold")
        return float((outside[-1] + 1) * self.dt) if outside.size else 0.0

    def setpoint(self, signal: str, duration: float, *, channels="all", amplitude=1.0, frequency: float = 0.25,
                 widths: tuple[float, float] = (1.5, 4.0), seed: int = 0) -> tuple[np.ndarray, dict]:
        """Set-points about the operating point for an identification experiment.

        Parameters
        ----------
        signal : {"square", "varying"}
            Square waves at ``frequency`` times 1, 2, 4, ... on the active channels in turn,
            or varying square waves with independent seeds (module docstring).
        duration : float
            Length (s).
        channels : "all" or iterable of int
            Active channels (1-based); the others hold their operating point.
        amplitude : float or sequence
            Excursion about the operating point (output units), one value or one per channel.
        frequency : float
            Base frequency of the square waves (Hz).
        widths : (float, float)
            Pulse widths of the varying square waves in units of the channel's settling time.
        seed : int
            Seed of the pulse widths; channel j uses ``seed + j``.

        Returns
        -------
        r : ndarray, shape (samples, channels)
        excitation : dict
            What was applied, for the record's ``source.excitation``.
        """
        if signal not in SIGNALS:
            raise ConfigError(f"'signal': {signal!r}; expected one of {', '.join(SIGNALS)}")
        active = self._active(channels)
        amplitudes = np.broadcast_to(np.asarray(amplitude, float), (self.channels,))
        if amplitudes.shape != (self.channels,) or not np.all((amplitudes > 0) & np.isfinite(amplitudes)):
            raise ConfigError(f"'amplitude': {amplitude!r}; expected one positive value or {self.channels}")
        if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration / self.dt >= 1.5):
            raise ConfigError(f"'duration': {duration!r} s at dt {self.dt} s; expected at least 2 samples")
        r = np.tile(self.plant.y0, (int(round(duration / self.dt)), 1))
        detail = {}
        for rank, j in enumerate(active):
            a = float(amplitudes[j - 1])
            if signal == "square":
                f = frequency * 2.0**rank
                r[:, j - 1] += square_wave(duration, self.dt, frequency=f, amplitude=a)[1]
                detail[str(j)] = {"amplitude": a, "frequency_hz": f}
            else:
                settle = self.settling_time(j, swing=2.0 * a)
                r[:, j - 1] += varying_square_wave(duration, self.dt, settle, amplitude=a, widths=widths,
                                                   seed=seed + j)[1]
                detail[str(j)] = {"amplitude": a, "settling_time_s": settle, "seed": seed + j,
                                  "pulse_widths_in_settling_times": list(widths)}
        return r, {"signal": f"{signal} wave" if signal == "square" else "varying square wave",
                   "channels": detail, "duration_s": float(duration)}

    def experiment(self, signal: str, duration: float, *, name: str = "rig", **options) -> MimoRecord:
        """:meth:`setpoint` then :meth:`run`; the excitation goes into ``source.excitation``."""
        r, excitation = self.setpoint(signal, duration, **options)
        return self.run(r, name=name, metadata={"source": {"excitation": excitation}})

    def _check_channel(self, channel):
        if not (isinstance(channel, (int, np.integer)) and 1 <= channel <= self.channels):
            raise ConfigError(f"'channel': {channel!r}; expected 1..{self.channels}")

    def _active(self, channels) -> list[int]:
        if isinstance(channels, str) and channels == "all":
            return list(range(1, self.channels + 1))
        active = [channels] if isinstance(channels, (int, np.integer)) else list(channels)
        if not active or len(set(active)) != len(active):
            raise ConfigError(f"'channels': {channels!r}; expected 'all' or distinct channels 1..{self.channels}")
        for j in active:
            self._check_channel(j)
        return sorted(int(j) for j in active)

    def _simulate(self, r: np.ndarray, noise_std: float) -> tuple[np.ndarray, np.ndarray]:
        K = self.controller()
        Ak, Bk, Ck, Dk = (np.asarray(M, dtype=float) for M in (K.A, K.B, K.C, K.D))
        noise = np.random.default_rng(self.seed).standard_normal(r.shape) * noise_std
        step = self.plant.step_function(self.dt, int(self.substeps))
        return _loop(step, self.plant, Ak, Bk, Ck, Dk, r, noise, self.quantum, self.saturation)


def _loop(step, plant, Ak, Bk, Ck, Dk, r, noise, quantum, saturation):
    n = r.shape[0]
    x, xk = tuple(float(v) for v in plant.x0), np.zeros(Ak.shape[0])
    u0, output = plant.u0, plant.output
    u_out, y_out = np.empty((n, plant.ninputs)), np.empty((n, plant.noutputs))
    for k in range(n):
        y = np.asarray(output(np.asarray(x)), float) + noise[k]
        if quantum:
            y = quantum * np.round(y / quantum)
        e = r[k] - y
        u = np.clip(u0 + Ck @ xk + Dk @ e, -saturation, saturation)
        xk = Ak @ xk + Bk @ e
        u_out[k], y_out[k] = u, y
        x = tuple(float(v) for v in step(x, tuple(u.tolist())))
    return u_out, y_out


def _check_controllers(controllers, plant: NonlinearPlant):
    if isinstance(controllers, (control.StateSpace, control.TransferFunction)):
        if controllers.ninputs != plant.noutputs or controllers.noutputs != plant.ninputs:
            raise ModelError(f"'controllers': {controllers.noutputs} outputs x {controllers.ninputs} inputs; expected "
                             f"{plant.ninputs} x {plant.noutputs} (plant inputs x plant outputs)")
        return controllers
    controllers = tuple(controllers) if isinstance(controllers, (list, tuple)) else (controllers,)
    if not all(isinstance(c, PDController) for c in controllers):
        raise ConfigError("'controllers': expected PDController objects (one per channel) or a python-control system")
    if not (len(controllers) == plant.noutputs == plant.ninputs):
        raise ConfigError(f"'controllers': {len(controllers)} PD controllers for a plant with {plant.ninputs} inputs "
                          f"and {plant.noutputs} outputs; expected one per channel (a square plant)")
    return controllers
