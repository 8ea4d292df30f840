"""Figure builders for the report, drawn from arrays that stages stored in their artifacts.

Nothing here evaluates a model: every curve arrives computed (the report layer never
recomputes results). Figures are ``matplotlib.figure.Figure`` objects made without pyplot, so
no global state or display backend is involved, and every builder is a module-level function
of plain data, so a :class:`~reports.document.Plot` of it can be drawn in another process.

Readable at a glance: legends sit below the axes, outside the data; reference curves (the
thesis's models, set-points, bounds) are dashed or grey; measured data are markers and a
model's output is a line, with the residual in a panel of its own.

Light to draw (a report has some thirty figures, each saved as SVG and PDF): margins are fixed
in inches (:func:`_place`) instead of matplotlib's constrained layout, which measured every
text of a figure in an extra pass and was about half of the report's drawing time; log axes
carry plain-text labels and no minor ticks; long curves are thinned to what a page shows.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullLocator

__all__ = ["bode_figure", "magnitude_figure", "cover_figure", "time_figure", "iteration_figure", "path_figure",
           "bar_figure", "fit_figure", "REFERENCE_PREFIX"]

_SIZE = (7.0, 3.8)
# Curves whose label starts with this are references (the thesis's): dashed, drawn beneath.
REFERENCE_PREFIX = "thesis"


_POINTS = 1200


def _thin(x, y):
    """At most about 1,200 points of a curve: a 7-inch figure shows no more, and drawing every
    sample of a 5,000-sample trial in two formats was most of the report's time."""
    x, y = np.asarray(x), np.asarray(y)
    step = max(1, int(np.ceil(x.size / _POINTS)))
    if step == 1:
        return x, y
    keep = np.r_[np.arange(0, x.size, step), x.size - 1] if (x.size - 1) % step else np.arange(0, x.size, step)
    return x[keep], y[keep]


def _curve(omega, value):
    """A response given on the figure's grid, or as its own (omega, response) pair, thinned."""
    if isinstance(value, tuple):
        return _thin(value[0], value[1])
    return _thin(omega, value)


def _style(label: str) -> dict:
    if label.startswith(REFERENCE_PREFIX):
        return {"linestyle": "--", "linewidth": 1.3, "zorder": 1}
    return {"linewidth": 1.2, "zorder": 2}


def bode_figure(omega: np.ndarray, responses: Mapping[str, np.ndarray], title: str = "") -> Figure:
    """Magnitude (dB) and phase (deg) against frequency for each labelled complex response.

    A response is an array on ``omega`` or an ``(omega, response)`` pair on its own grid.
    """
    figure = Figure(figsize=(7.0, 5.6))
    mag, phase = figure.subplots(2, 1, sharex=True)
    for label, value in responses.items():
        w, response = (value if isinstance(value, tuple) else (omega, value))
        response = np.asarray(response)
        mag.semilogx(*_thin(w, 20 * np.log10(np.abs(response))), label=label, **_style(label))
        # unwrapped on every point, then thinned: gaps between kept points may exceed pi
        phase.semilogx(*_thin(w, np.degrees(np.unwrap(np.angle(response)))), label=label, **_style(label))
    mag.set_ylabel("magnitude (dB)")
    phase.set_ylabel("phase (deg)")
    phase.set_xlabel("frequency (rad/s)")
    for ax in (mag, phase):
        ax.grid(True, alpha=0.3)
    if title:
        mag.set_title(title)
    _log_labels(mag, phase)
    _place(figure, _legend(figure, mag), title=bool(title))
    return figure


def magnitude_figure(omega: np.ndarray, curves: Mapping[str, np.ndarray], *, ylabel: str,
                     bound: float | None = None, title: str = "") -> Figure:
    """Real-valued curves against log frequency (e.g. |W1 S| + |W2 T|), with an optional bound line."""
    figure = Figure(figsize=_SIZE)
    ax = figure.subplots()
    for label, value in curves.items():
        w, curve = _curve(omega, value)
        ax.semilogx(w, curve, label=label, **_style(label))
    if bound is not None:
        ax.axhline(bound, color="k", linestyle=":", linewidth=0.9, label=f"bound {bound:g}")
    return _finish(figure, ax, "frequency (rad/s)", ylabel, title)


def cover_figure(omega: np.ndarray, relative: np.ndarray, curves: Mapping[str, np.ndarray], *, label: str,
                 ylabel: str, title: str = "") -> Figure:
    """A set of curves drawn alike under one legend entry (e.g. |G_i/Gn - 1| of an uncertainty set,
    columns of ``relative``), and labelled curves over them (the weights), on log-log axes."""
    figure = Figure(figsize=_SIZE)
    ax = figure.subplots()
    relative = np.asarray(relative)
    for k in range(relative.shape[1]):
        ax.loglog(*_thin(omega, relative[:, k]), color="0.6", linewidth=0.6, zorder=1,
                  label=label if k == 0 else "_nolegend_")
    for name, value in curves.items():
        w, curve = _curve(omega, value)
        ax.loglog(w, curve, label=name, **_style(name))
    return _finish(figure, ax, "frequency (rad/s)", ylabel, title)


def time_figure(t: np.ndarray, series: Mapping[str, np.ndarray], *, ylabel: str, title: str = "",
                reference: str | None = None) -> Figure:
    """Signals against time on one axis; the series named ``reference`` is drawn dashed, in grey."""
    figure = Figure(figsize=_SIZE)
    ax = figure.subplots()
    for label, values in series.items():
        style = {"color": "0.45", "linestyle": "--", "linewidth": 1.0} if label == reference else {"linewidth": 1.0}
        ax.plot(*_thin(t, values), label=label, **style)
    return _finish(figure, ax, "time (s)", ylabel, title)


def fit_figure(t: np.ndarray, setpoint: np.ndarray, measured: np.ndarray, model: np.ndarray, *,
               ylabel: str, title: str = "") -> Figure:
    """Measured output (markers) and model output (line) over the set-point, and their difference.

    The residual panel is what makes a good fit readable: on the output's scale the two curves
    coincide.
    """
    figure = Figure(figsize=(7.0, 5.0))
    top, bottom = figure.subplots(2, 1, sharex=True, height_ratios=(2.2, 1))
    step = max(1, t.size // 400)
    top.plot(*_thin(t, setpoint), color="0.55", linestyle="--", linewidth=0.9, label="set-point r")
    top.plot(t[::step], measured[::step], linestyle="none", marker="o", markersize=2.2, color="k",
             label=f"measured y (every {step}th sample)" if step > 1 else "measured y")
    top.plot(*_thin(t, model), color="C1", linewidth=1.1, label="model output")
    top.set_ylabel(ylabel)
    bottom.plot(*_thin(t, measured - model), color="C3", linewidth=0.8, label="measured - model")
    bottom.axhline(0.0, color="k", linewidth=0.6)
    bottom.set_ylabel("residual")
    bottom.set_xlabel("time (s)")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    if title:
        top.set_title(title)
    _place(figure, _legend(figure, top, bottom), title=bool(title))
    return figure


def iteration_figure(series: Mapping[str, Sequence[float]], *, ylabel: str, log: bool = True,
                     title: str = "", legend: bool = True) -> Figure:
    """A norm (or other scalar) per iteration, iterations numbered from 1."""
    figure = Figure(figsize=_SIZE)
    ax = figure.subplots()
    many = len(series) > 8
    for label, values in series.items():
        values = np.asarray(values, dtype=float)
        style = {"linewidth": 0.7, "alpha": 0.6} if many else {"marker": "o", "markersize": 3}
        ax.plot(np.arange(1, values.size + 1), values, label=label, **style)
    if log:
        ax.set_yscale("log")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    return _finish(figure, ax, "iteration", ylabel, title, legend=legend)


def path_figure(paths: Mapping[str, tuple[np.ndarray, np.ndarray]], *, title: str = "",
                reference: str | None = None) -> Figure:
    """Planar paths (x, y) with equal axes, e.g. end-effector positions."""
    figure = Figure(figsize=(5.6, 5.6))
    ax = figure.subplots()
    for label, (x, y) in paths.items():
        style = {"color": "0.45", "linestyle": "--"} if label == reference else {}
        ax.plot(*_thin(x, y), label=label, linewidth=1.0, **style)
    ax.set_aspect("equal", adjustable="datalim")
    return _finish(figure, ax, "x (m)", "y (m)", title)


def bar_figure(labels: Sequence[str], values: Sequence[float], *, ylabel: str, title: str = "") -> Figure:
    """One bar per label (e.g. seconds per stage)."""
    figure = Figure(figsize=_SIZE)
    ax = figure.subplots()
    ax.bar(range(len(values)), values)
    ax.set_xticks(range(len(values)), labels, rotation=45, ha="right", fontsize=8)
    # rotated labels hang below the axes: about 0.7 of their length at 8 pt (0.06 in a character)
    hanging = 0.06 * 0.71 * max((len(str(label)) for label in labels), default=0)
    return _finish(figure, ax, None, ylabel, title, legend=False, below=0.2 + hanging)


_SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")


def _power_label(value: float, _position=None) -> str:
    """A log-axis label as plain text, 10 with a superscript exponent (10⁻³) for powers of ten.

    Plain text, not mathtext: matplotlib parses every mathtext label anew for each figure and
    format, which made the report's log-frequency figures several times slower to save.
    """
    if value <= 0:
        return ""
    exponent = np.log10(value)
    if abs(exponent - round(exponent)) > 1e-9:
        return f"{value:g}"
    exponent = int(round(exponent))
    return {0: "1", 1: "10"}.get(exponent, "10" + str(exponent).translate(_SUPERSCRIPT))


def _log_labels(*axes) -> None:
    """Plain-text labels on log axes and no minor ticks (a grid line at each decade): every tick
    is a handful of artists to lay out and draw in both formats, and eight decades of minor ticks
    were a good part of a Bode plot's time."""
    for ax in axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "log":
                axis.set_major_locator(LogLocator(base=10.0, numticks=12))
                axis.set_major_formatter(FuncFormatter(_power_label))
                axis.set_minor_locator(NullLocator())


def _finish(figure: Figure, ax, xlabel: str | None, ylabel: str, title: str, legend: bool = True,
            below: float | None = None) -> Figure:
    """Labels, a light grid, the legend below the axes, the title, the margins."""
    _log_labels(ax)
    if xlabel:
        ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title)
    rows = _legend(figure, ax) if legend else 0
    _place(figure, rows, title=bool(title), below=below)
    return figure


def _legend(figure: Figure, *axes) -> int:
    """One legend for the figure, below the axes (outside the data), entries in columns; its rows."""
    handles, labels = [], []
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    if not labels:
        return 0
    longest = max(len(label) for label in labels)
    columns = max(1, min(len(labels), 3 if longest < 28 else 2 if longest < 45 else 1))
    figure.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.01), ncols=columns, fontsize=8,
                  frameon=False, borderaxespad=0.2)
    return -(-len(labels) // columns)


# Margins in inches: the left one holds tick labels of up to about seven characters and the
# y label; below the axes the tick labels and the x label; a legend row at 8 pt takes 0.19 in.
_LEFT, _RIGHT, _TOP, _TITLE, _BELOW, _ROW, _GAP = 0.85, 0.2, 0.15, 0.3, 0.55, 0.19, 0.12


def _place(figure: Figure, legend_rows: int, *, title: bool = False, below: float | None = None) -> None:
    """Fixed margins around the axes (see :data:`_LEFT` ...), the legend's rows below them, and
    a small gap between stacked axes (they share x, the upper one has no x label)."""
    width, height = figure.get_size_inches()
    bottom = (_BELOW if below is None else below) + legend_rows * _ROW + (0.1 if legend_rows else 0.0)
    top = _TOP + (_TITLE if title else 0.0)
    stacked = max(len(figure.axes), 1)
    axes_height = (height - top - bottom - (stacked - 1) * _GAP) / stacked
    figure.subplots_adjust(left=_LEFT / width, right=1 - _RIGHT / width, bottom=bottom / height,
                           top=1 - top / height, hspace=_GAP / max(axes_height, 1e-3))
