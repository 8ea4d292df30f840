"""Figure builders for the report, drawn from arrays that stages stored in their artifacts.

Nothing here evaluates a model: every curve arrives computed (the report layer never
recomputes results). Figures are ``matplotlib.figure.Figure`` objects made without pyplot, so
no global state or display backend is involved.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

__all__ = ["bode_figure", "magnitude_figure", "time_figure", "iteration_figure", "path_figure", "bar_figure"]

_SIZE = (7.0, 3.6)


def bode_figure(omega: np.ndarray, responses: Mapping[str, np.ndarray], title: str = "") -> Figure:
    """Magnitude (dB) and phase (deg) against frequency for each labelled complex response."""
    figure = Figure(figsize=(7.0, 5.4), layout="constrained")
    mag, phase = figure.subplots(2, 1, sharex=True)
    for label, response in responses.items():
        response = np.asarray(response)
        mag.semilogx(omega, 20 * np.log10(np.abs(response)), label=label)
        phase.semilogx(omega, np.degrees(np.unwrap(np.angle(response))), label=label)
    mag.set_ylabel("magnitude (dB)")
    phase.set_ylabel("phase (deg)")
    phase.set_xlabel("frequency (rad/s)")
    mag.legend(fontsize=8)
    for ax in (mag, phase):
        ax.grid(True, which="both", alpha=0.3)
    if title:
        mag.set_title(title)
    return figure


def magnitude_figure(omega: np.ndarray, curves: Mapping[str, np.ndarray], *, ylabel: str,
                     bound: float | None = None, title: str = "") -> Figure:
    """Real-valued curves against log frequency (e.g. |W1 S| + |W2 T|), with an optional bound line."""
    figure = Figure(figsize=_SIZE, layout="constrained")
    ax = figure.subplots()
    for label, curve in curves.items():
        ax.semilogx(omega, curve, label=label)
    if bound is not None:
        ax.axhline(bound, color="k", linestyle="--", linewidth=0.8, label=f"bound {bound:g}")
    return _finish(figure, ax, "frequency (rad/s)", ylabel, title)


def time_figure(t: np.ndarray, series: Mapping[str, np.ndarray], *, ylabel: str, title: str = "") -> Figure:
    """Signals against time on one axis."""
    figure = Figure(figsize=_SIZE, layout="constrained")
    ax = figure.subplots()
    for label, values in series.items():
        ax.plot(t, values, label=label, linewidth=1.0)
    return _finish(figure, ax, "time (s)", ylabel, title)


def iteration_figure(series: Mapping[str, Sequence[float]], *, ylabel: str, log: bool = True,
                     title: str = "") -> Figure:
    """A norm (or other scalar) per iteration, iterations numbered from 1."""
    figure = Figure(figsize=_SIZE, layout="constrained")
    ax = figure.subplots()
    for label, values in series.items():
        values = np.asarray(values, dtype=float)
        ax.plot(np.arange(1, values.size + 1), values, marker="o", markersize=3, label=label)
    if log:
        ax.set_yscale("log")
    return _finish(figure, ax, "iteration", ylabel, title)


def path_figure(paths: Mapping[str, tuple[np.ndarray, np.ndarray]], *, title: str = "") -> Figure:
    """Planar paths (x, y) with equal axes, e.g. end-effector positions."""
    figure = Figure(figsize=(5.0, 5.0), layout="constrained")
    ax = figure.subplots()
    for label, (x, y) in paths.items():
        ax.plot(x, y, label=label, linewidth=1.0)
    ax.set_aspect("equal", adjustable="datalim")
    return _finish(figure, ax, "x (m)", "y (m)", title)


def bar_figure(labels: Sequence[str], values: Sequence[float], *, ylabel: str, title: str = "") -> Figure:
    """One bar per label (e.g. seconds per stage)."""
    figure = Figure(figsize=_SIZE, layout="constrained")
    ax = figure.subplots()
    ax.bar(range(len(values)), values)
    ax.set_xticks(range(len(values)), labels, rotation=45, ha="right", fontsize=8)
    return _finish(figure, ax, None, ylabel, title, legend=False)


def _finish(figure: Figure, ax, xlabel: str | None, ylabel: str, title: str, legend: bool = True) -> Figure:
    """Labels, a light grid (minor lines too on log axes), the legend and the title."""
    if xlabel:
        ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    if legend:
        ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    return figure
