"""The rig's nonlinearities in the digital loop: encoder quantization, measurement noise, DAC saturation.

A trial with them is no longer a convolution: :func:`rig_trial` runs the digital loop of a
:class:`ilc.sampled.SampledLoop` sample by sample (the encoder reads, the controller computes,
the DAC clips, the ZOH plant advances), compiled by numba (:func:`ilc._kernels.rig_trial`), with
the Python loop kept as the reference; both sum each row of the one-step product left to right,
so they agree bit for bit, quantization included.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ilcbase.errors import ConfigError, ModelError

from ._checks import check_choice
from .sampled import SampledLoop

__all__ = ["RIG_KERNELS", "RigEffects", "rig_trial"]

RIG_KERNELS = ("compiled", "python")


@dataclass(frozen=True)
class RigEffects:
    """Nonlinearities of the rig in the digital loop (all None: the linear loop).

    Attributes
    ----------
    quantization : float or None
        Encoder resolution (deg): the controller sees the measured angle rounded to a multiple.
    noise : float or None
        Standard deviation (deg) of Gaussian measurement noise, added before the encoder rounds.
    saturation : float or None
        DAC limit (V): the command applied to the plant is clipped to +-saturation.
    seed : int
        Seed of the noise (``numpy.random.default_rng``); each trial draws its own noise.
    """

    quantization: float | None = None
    noise: float | None = None
    saturation: float | None = None
    seed: int = 0

    def __post_init__(self):
        for name in ("quantization", "noise", "saturation"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float, np.floating))
                                      or not (math.isfinite(value) and value > 0)):
                raise ConfigError(f"'{name}' = {value!r}: expected a positive number or None")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ConfigError(f"'seed' = {self.seed!r}: expected a nonnegative integer")

    @property
    def active(self) -> bool:
        return any(getattr(self, n) is not None for n in ("quantization", "noise", "saturation"))

    def to_dict(self) -> dict:
        return dict(self.__dict__)

    @classmethod
    def from_dict(cls, record: dict) -> "RigEffects":
        return cls(**record)


def rig_trial(loop: SampledLoop, reference: np.ndarray, learned: np.ndarray, effects: RigEffects,
              noise: np.ndarray | None = None, *, kernel: str = "compiled") -> tuple[np.ndarray, np.ndarray]:
    """One trial of a digital loop with the rig's nonlinearities, sample by sample.

    At sample n the encoder reads m = q(y + noise) (q: rounding to ``quantization``), the
    controller computes U = F C (y_d - m), the DAC applies u = sat(U + V) and the ZOH plant
    advances. With a biproper plant model (feedthrough D_G) the reading depends on the
    command of the same sample: the loop equation is solved exactly without quantization
    (u = sat(b - D_C D_G u) has one solution when 1 + D_C D_G > 0), and the rounding is then
    applied to that consistent reading, so its effect on u is below |D_C D_G| of a count.

    ``kernel``: "compiled" (:func:`ilc._kernels.rig_trial`) or "python", the reference loop.
    Both do the same floating-point operations in the same order (each row of the one-step
    product summed left to right), so they give the same samples bit for bit, quantized
    readings included: a reading on the edge of a count is rounded the same way by both.

    Returns
    -------
    (e, u) : ndarray, ndarray
        The tracking error y_d - y of the true (noise-free) output, and the applied command.
    """
    check_choice(kernel, "kernel", RIG_KERNELS)
    if not loop.digital:
        raise ModelError("rig effects need a digital loop (a discrete controller): see digital_loop")
    Gd, K = loop.parts
    step, read = _rig_matrices(Gd, K)
    # z = [plant state; controller state; this sample's command; controller input]; one matrix
    # product per sample gives the next z and its (C_G x_G, C_K x_K): the recursion is the
    # cost of a trial
    advance = np.ascontiguousarray(np.vstack([step, read @ step]))
    reference, learned = (np.ascontiguousarray(x, dtype=float) for x in (reference, learned))
    noise = np.zeros(reference.size) if noise is None else np.ascontiguousarray(noise, dtype=float)
    options = (float(Gd.D[0, 0]), float(K.D[0, 0]), effects.quantization or 0.0,
               math.inf if effects.saturation is None else float(effects.saturation))
    errors, applied = np.empty(reference.size), np.empty(reference.size)
    if kernel == "python":
        _rig_loop(advance, reference, learned, noise, *options, errors, applied)
    else:
        from ._kernels import rig_trial as compiled   # numba: imported only where a rig trial runs

        compiled(advance, reference, learned, noise, *options, errors, applied)
    return errors, applied


def _rig_loop(advance, reference, learned, noise, dg, dk, q, limit, errors, applied):
    """The reference loop of :func:`ilc._kernels.rig_trial` (same arguments), in Python floats."""
    n = advance.shape[1] - 2
    rows = advance.tolist()
    z, plant_free, free = [0.0] * (n + 2), 0.0, 0.0
    for i, (yd, v, w) in enumerate(zip(reference.tolist(), learned.tolist(), noise.tolist())):
        reading = plant_free + w
        if dg:
            u0 = (free + dk * (yd - reading) + v) / (1.0 + dk * dg)
            reading += dg * min(max(u0, -limit), limit)
        if q:
            reading = q * round(reading / q)
        seen = yd - reading
        u = min(max(free + dk * seen + v, -limit), limit)
        errors[i], applied[i] = yd - (plant_free + dg * u), u
        z[n], z[n + 1] = u, seen
        out = []
        for row in rows:
            acc = 0.0
            for a, b in zip(row, z):
                acc += a * b
            out.append(acc)
        z, plant_free, free = out[:n + 2], out[n + 2], out[n + 3]


def _rig_matrices(Gd, K):
    """The one-step map of [x_G; x_K; u; e_seen] (last two rows zero: they are set each sample)
    and the rows giving (C_G x_G, C_K x_K)."""
    n_g, n_k = Gd.nstates, K.nstates
    n = n_g + n_k
    step = np.zeros((n + 2, n + 2))
    step[:n_g, :n_g], step[n_g:n, n_g:n] = Gd.A, K.A
    step[:n_g, n], step[n_g:n, n + 1] = Gd.B[:, 0], K.B[:, 0]
    read = np.zeros((2, n + 2))
    read[0, :n_g], read[1, n_g:n] = Gd.C[0], K.C[0]
    return step, read
