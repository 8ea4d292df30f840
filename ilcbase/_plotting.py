"""The shared frame of the results' ``plot()`` methods, in python-control's manner.

python-control 0.10.2's response objects plot themselves (``response.plot()``) and return a
:class:`control.ControlPlot`: ``.axes`` (a 2-D array of matplotlib axes), ``.lines`` (an array
of the same shape holding, per axes, the list of ``Line2D`` drawn), ``.figure`` and
``.legend``. The toolkit's results return the same class, so code written for python-control's
plots works on ours (``out.axes[0, 0].set_ylim(...)``, ``out.set_plot_title(...)``).

Two choices differ from python-control and are stated in every ``plot()``:

- ``ax=None`` draws into a new pyplot figure; python-control reuses the current figure when
  its axes have the right shape, which overlays a second call on the first. ``ax=`` (one
  axes, or an array of the documented shape) draws into axes the caller made.
- matplotlib is imported inside these functions only: a result module does not import it at
  import time. (python-control itself imports ``matplotlib.pyplot`` when ``import control``
  runs, so in a process that has imported the toolkit matplotlib is loaded anyway; the rule
  keeps the toolkit's own modules free of it and costs nothing.)

Frequency responses are drawn by :func:`control.bode_plot` of the result's
:class:`control.FrequencyResponseData` (``to_frd()``), so a Bode plot looks like any other
python-control Bode plot.
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

import numpy as np

from .errors import ConfigError

__all__ = ["Canvas", "bode", "check_choice", "check_grid", "check_trials", "fit_panels", "frd", "per_trial", "time_panels"]

_GRID = {"which": "both", "alpha": 0.3}


class Canvas:
    """Axes of a given shape to draw on, and the :class:`control.ControlPlot` of what was drawn.

    Parameters
    ----------
    ax : matplotlib Axes, array of Axes or None
        Where to draw: ``shape`` axes (one Axes when ``shape`` is (1, 1)); None for a new
        pyplot figure.
    shape : (int, int)
        Rows and columns of axes the plot needs.
    sharex : bool
        New figures only: the panels share the x axis.
    """

    def __init__(self, ax, shape: tuple[int, int] = (1, 1), *, sharex: bool = True):
        self.axes = _axes(ax, shape, sharex)
        self._first = [len(a.get_lines()) for a in self.axes.flat]

    def __getitem__(self, index):
        return self.axes[index]

    def finish(self, *, legend: bool = True, title: str | None = None):
        """Grids, a legend on each axes with labelled lines, the title; the ControlPlot."""
        import control

        lines = np.empty(self.axes.shape, dtype=object)
        legends = np.empty(self.axes.shape, dtype=object)
        for k, (index, ax) in enumerate(np.ndenumerate(self.axes)):
            lines[index] = list(ax.get_lines()[self._first[k]:])
            ax.grid(True, **_GRID)
            labelled = any(not h.get_label().startswith("_") for h in ax.get_legend_handles_labels()[0])
            legends[index] = ax.legend(loc="best", fontsize="small") if legend and labelled else None
        figure = self.axes.flat[0].figure
        if title:
            self.axes.flat[0].set_title(title)
        return control.ControlPlot(lines, self.axes, figure, legend=legends)


def _axes(ax, shape, sharex) -> np.ndarray:
    import matplotlib.axes

    if ax is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(*shape, squeeze=False, sharex=sharex, layout="constrained",
                               figsize=(6.4, 2.4 + 2.0 * shape[0]))
        return axes
    array = np.empty(1, dtype=object)
    array[0] = ax
    if not isinstance(ax, matplotlib.axes.Axes):
        array = np.asarray(ax, dtype=object)
    if array.size != shape[0] * shape[1] or not all(isinstance(a, matplotlib.axes.Axes) for a in array.flat):
        kinds = sorted({type(a).__name__ for a in array.flat})
        expected = "one matplotlib Axes" if shape == (1, 1) else f"an array of {shape[0]} x {shape[1]} matplotlib Axes"
        raise ConfigError(f"'ax': {array.size} object(s) of type {', '.join(kinds)}; expected {expected} "
                          "(or None for a new figure)")
    return array.reshape(shape)


def frd(response: np.ndarray, omega: np.ndarray, dt: float = 0, name: str | None = None):
    """A :class:`control.FrequencyResponseData` from ``response`` of shape (n_freq, outputs, inputs).

    python-control orders the data (outputs, inputs, frequencies); the toolkit's kernels
    (:func:`ilcbase.lti.freqresp`) put frequencies first.
    """
    import control

    data = np.moveaxis(np.asarray(response, dtype=complex), 0, -1)
    return control.FrequencyResponseData(data, np.asarray(omega, float), dt=dt, name=name)


def bode(responses: Sequence[Any], labels: Sequence[str], ax, *, title: str | None = None):
    """:func:`control.bode_plot` of FRD objects into a (2 outputs, inputs) grid of axes."""
    import control

    first = responses[0]
    canvas = Canvas(ax, (2 * first.noutputs, first.ninputs))
    plot = control.bode_plot(list(responses), ax=canvas.axes, title=title)
    # labels are set on the lines afterwards: python-control 0.10.2's `label=` fails on non-square
    # MIMO data (its label array is shaped inputs x outputs and indexed outputs x inputs), and a
    # system's name may not hold a '.'
    legends = np.empty(plot.axes.shape, dtype=object)
    for index, a in np.ndenumerate(plot.axes):
        for line, label in zip(plot.lines[index], labels):
            line.set_label(str(label))
        legend = plot.legend[index] if np.ndim(plot.legend) else plot.legend
        legends[index] = None if legend is None else a.legend(loc="best", fontsize="small")
        a.grid(True, **_GRID)
    return control.ControlPlot(plot.lines, plot.axes, plot.figure, legend=legends)


def check_choice(value: str, name: str, choices: Iterable[str]) -> str:
    choices = tuple(choices)
    if value not in choices:
        raise ConfigError(f"'{name}': {value!r}; expected one of {', '.join(map(repr, choices))}")
    return value


def check_trials(trials, count: int, default: Sequence[int]) -> list[int]:
    """Trial numbers 1..count (the thesis numbers trials from 1); ``default`` when None."""
    chosen = list(default) if trials is None else list(np.atleast_1d(trials))
    ok = chosen and all(isinstance(k, (int, np.integer)) and not isinstance(k, bool) and 1 <= k <= count
                        for k in chosen)
    if not ok:
        raise ConfigError(f"'trials': {trials!r}; expected trial numbers from 1 to {count}")
    return [int(k) for k in dict.fromkeys(chosen)]


def check_grid(omega, name: str = "omega") -> np.ndarray:
    """A frequency grid for an FRD: 1-D, finite, >= 0, increasing (rad/s)."""
    try:
        grid = np.atleast_1d(np.asarray(omega, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError(f"'{name}': {omega!r}; expected an array of frequencies in rad/s") from None
    if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(grid < 0) \
            or np.any(np.diff(grid) <= 0):
        raise ConfigError(f"'{name}': expected a non-empty 1-D array of finite, increasing frequencies >= 0 "
                          f"(rad/s), got {grid.size} values")
    return grid


def fit_panels(ax, t, measured, model, *, setpoint=None, model_label: str = "model", ylabel: str = "y",
               title: str | None = None):
    """Measured output (markers) and model output (line), the set-point dashed; the residual below.

    Axes 2 x 1: on the output's scale a good fit hides the measurement under the model, so the
    difference gets a panel of its own.
    """
    canvas = Canvas(ax, (2, 1))
    top, bottom = canvas[0, 0], canvas[1, 0]
    t, measured, model = (np.asarray(v, float) for v in (t, measured, model))
    if setpoint is not None:
        top.plot(t, setpoint, "--", color="0.5", linewidth=0.9, label="set-point r")
    step = max(1, t.size // 400)
    top.plot(t[::step], measured[::step], "o", color="k", markersize=2.0,
             label="measured y" + (f" (every {step}th sample)" if step > 1 else ""))
    top.plot(t, model, color="C1", linewidth=1.1, label=model_label)
    top.set_ylabel(ylabel)
    bottom.plot(t, measured - model, color="C3", linewidth=0.8, label="measured - model")
    bottom.axhline(0.0, color="k", linewidth=0.6)
    bottom.set_ylabel("residual")
    bottom.set_xlabel("time (s)")
    return canvas.finish(title=title)


def per_trial(ax, series, *, limits=None, ylabel: str, title: str | None = None):
    """Scalars per trial (numbered from 1) on a log axis; ``limits`` (label -> value, or None) dashed."""
    from matplotlib.ticker import MaxNLocator

    canvas = Canvas(ax)
    a = canvas[0, 0]
    for k, (label, values) in enumerate(series.items()):
        values = np.asarray(values, dtype=float)
        a.semilogy(np.arange(1, values.size + 1), values, "o-", color=f"C{k % 10}", markersize=3, label=label)
        limit = (limits or {}).get(label)
        if limit is not None and limit > 0:
            a.axhline(limit, color=f"C{k % 10}", linestyle="--", linewidth=0.9, label=f"{label}: limit {limit:.4g}")
    a.set_xlabel("trial k")
    a.set_ylabel(ylabel)
    a.xaxis.set_major_locator(MaxNLocator(integer=True))
    return canvas.finish(title=title)


def time_panels(ax, t, panels, *, title: str | None = None):
    """One axes per panel, stacked: ``panels`` is a list of (ylabel, {label: signal}); labels
    starting with "limit" are drawn dashed in black."""
    canvas = Canvas(ax, (len(panels), 1))
    for row, (ylabel, signals) in enumerate(panels):
        a = canvas[row, 0]
        for label, signal in signals.items():
            style = {"color": "k", "linestyle": "--", "linewidth": 0.9} if label.startswith("limit") \
                else {"linewidth": 1.0}
            a.plot(t, signal, label=label, **style)
        a.set_ylabel(ylabel)
    canvas[-1, 0].set_xlabel("time (s)")
    return canvas.finish(title=title)
