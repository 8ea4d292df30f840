"""Perturbed re-identifications by bootstrap of the residuals: plants the data cannot tell apart.

The selected model is refitted on synthetic outputs made of its own simulated response plus a
resampling of its own residuals (Efron & Tibshirani 1993, ch. 8-9, residual bootstrap of a
regression). Residuals of a misspecified or closed-loop fit are correlated, so they are
resampled in blocks of consecutive samples (the moving-block bootstrap of Kunsch 1989), which
keeps their correlation over a block. Each synthetic record is identified by the same route,
kind of fit and order, and its plant recovered the same way, so the spread of the plants is the
estimation uncertainty of that procedure. The structures regenerate their data as

    ARX  y* = (B/A) x + (1/A) e*      OE  y* = (B/F) x + e*      BJ  y* = (B/F) x + (C/D) e*
"""

from __future__ import annotations

import control
import numpy as np
import scipy.signal

from ilcbase.errors import DataError, ModelError
from ilcbase.lti import is_stable

from .arx import ArxModel
from .candidates import Candidate, fit_model, plant_from_model
from .closed_loop import indirect
from .d2c import d2c
from .decimation import to_sample_time
from .pem import pem_residuals

__all__ = ["bootstrap_plants", "BLOCK_LENGTH"]

BLOCK_LENGTH = 50


def bootstrap_plants(candidate: Candidate, controller, dt: float, count: int, seed: int = 0) -> list:
    """Up to ``count`` plants G(s) re-identified from bootstrap records of ``candidate``.

    Refits whose model or plant cannot be formed (an unstable T, no ZOH preimage) are
    dropped; the caller sees how many came back.
    """
    if count <= 0:
        return []
    model, x, y = candidate.model, candidate.x, candidate.y
    noise_free, residual = _split(model, x, y)
    if noise_free is None:
        return []
    rng = np.random.default_rng(seed)
    plants = []
    h = dt * candidate.decimation
    labels = ("y", "r" if candidate.closed_loop is not None else "u")
    for _ in range(count):
        y_star = noise_free + _regenerate(model, _blocks(residual, rng))
        try:
            refit = fit_model(candidate.fit.split("/")[0].split("+")[0], y_star, x, candidate.order, h,
                              "bootstrap", labels)
            plants.append(_plant(candidate, refit, controller, dt))
        except (DataError, ModelError):
            continue
    return plants


def _split(model, x, y):
    """(simulated response, residuals) of the fit on its own data; (None, None) if it diverges."""
    if isinstance(model, ArxModel):
        num = np.r_[np.zeros(model.nk), model.b]
        if not is_stable(model.model):
            return None, None
        residual = scipy.signal.lfilter(model.a, [1.0], y) - scipy.signal.lfilter(num, [1.0], x)
        return scipy.signal.lfilter(num, model.a, x), residual
    residual = pem_residuals(model, y, x)
    return scipy.signal.lfilter(np.r_[np.zeros(model.nk), model.b], model.f, x), residual


def _regenerate(model, e):
    if isinstance(model, ArxModel):
        return scipy.signal.lfilter([1.0], model.a, e)
    return e if model.structure == "oe" else scipy.signal.lfilter(model.c, model.d, e)


def _blocks(residual, rng):
    n = residual.size
    length = min(BLOCK_LENGTH, n)
    starts = rng.integers(0, n - length + 1, size=-(-n // length))
    sample = np.concatenate([residual[s:s + length] for s in starts])[:n]
    return sample - sample.mean()


def _plant(candidate: Candidate, refit, controller, dt):
    if candidate.route == "thesis":
        T_s = d2c(control.ss(refit.model), "zoh", negative_real="pair")
        return indirect(T_s, controller.continuous()).system
    if candidate.closed_loop is None:
        G_d = plant_from_model(refit.model)
    else:
        T = refit.model if candidate.decimation == 1 else to_sample_time(refit.model, dt)
        G_d = indirect(T, controller.discrete(dt)).system
    return d2c(G_d, "zoh", negative_real="pair")
