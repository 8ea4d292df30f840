"""The report section of an ``ilc study``: mu over the parameter grid, the convergence map, the table.

Built from the study's artifact only (``study.json`` of :mod:`ilccli.study`: its table has a
row per point with the point's parameters and its results), like every other section: nothing
is recomputed. A grid over two parameters (the issue's W1 time constant x W2 high-frequency
gain) gets two maps: mu of (5.1) of each point's design (below 1: robust performance) and
whether the trials converged. Other studies (one parameter, more than two, random points, a
Monte Carlo run) get the table and a sentence saying why there is no map: a map of a random
sample or of three parameters would have to interpolate or hide values.

The figures are module-level builders of plain data (:class:`reports.document.Plot`), drawn by
:func:`reports.render.render_figures` like the other sections' figures.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .document import Document, Figure, Paragraph, Plot, Section, Table

__all__ = ["study_section", "study_document", "write_study_report", "grid_figure"]

_NAMES = {"w1_tau": "W1 time constant (s)", "w2_tau": "W2 time constant (s)", "w2_r0": "W2 low-frequency gain",
          "w2_rinf": "W2 high-frequency gain", "delta": "Delta", "noise": "noise (deg)"}
_RESULTS = {"mu": "mu", "order": "order", "rp": "RP", "rms": "final RMS (deg)", "converged": "converged",
            "monotone": "monotone", "samples": "samples", "stable": "stable", "worst_rms": "worst final RMS (deg)"}


def grid_figure(x: Sequence[float], y: Sequence[float], values, *, xlabel: str, ylabel: str, label: str,
                title: str = "", threshold: float | None = None, categories: Sequence[str] | None = None):
    """A map of ``values`` (len(y) x len(x)) over a grid, one cell per point, each cell labelled.

    ``threshold``: a contour of that value (mu = 1) drawn over the cells. ``categories``: the
    values are 0/1 flags named by these two labels (a two-colour map, no colour bar).
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure as MplFigure

    values = np.asarray(values, dtype=float)
    figure = MplFigure(figsize=(6.0, 4.2))
    ax = figure.subplots()
    columns, rows = np.arange(len(x)), np.arange(len(y))
    if categories is None:
        mesh = ax.pcolormesh(columns, rows, values, shading="nearest", cmap="viridis")
        figure.colorbar(mesh, ax=ax, label=label)
        if threshold is not None and len(x) > 1 and len(y) > 1 and values.min() < threshold < values.max():
            ax.contour(columns, rows, values, levels=[threshold], colors="w", linewidths=1.5)
        texts = [f"{v:.3g}" for v in values.ravel()]
    else:
        ax.pcolormesh(columns, rows, values, shading="nearest", cmap=ListedColormap(["#d62728", "#2ca02c"]),
                      vmin=0, vmax=1)
        texts = [categories[int(v)] for v in values.ravel()]
    for (i, j), text in zip(np.ndindex(values.shape), texts):
        ax.text(j, i, text, ha="center", va="center", fontsize=7, color="w")
    ax.set_xticks(columns, [f"{v:g}" for v in x], fontsize=8)
    ax.set_yticks(rows, [f"{v:g}" for v in y], fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    figure.subplots_adjust(left=0.14, right=0.97 if categories is not None else 0.92, bottom=0.13, top=0.9)
    return figure


def study_section(payload: Mapping[str, Any], *, key: str = "study") -> Section:
    """The section of a study artifact's payload (``read_artifact(path, "study").payload``)."""
    table, kind = payload["table"], payload["kind"]
    blocks: list = [Paragraph(_summary(payload))]
    varied = [k for k, v in payload["parameters"].items() if len(v) > 1] if kind == "grid" else []
    if kind == "grid" and len(varied) == 2 and table:
        blocks += _maps(payload, varied, key)
    elif kind != "monte_carlo":
        blocks.append(Paragraph(f"No map: the study is a {kind} over {len(payload['parameters'])} parameter(s) "
                                f"({', '.join(payload['parameters']) or 'none'}); the maps are drawn for a grid over "
                                "two parameters. Every point is in the table."))
    blocks.append(_table(payload, key))
    return Section(f"Study '{payload['name']}'", tuple(blocks), key=key)


def study_document(payload: Mapping[str, Any]) -> Document:
    return Document(f"ilc study '{payload['name']}'", f"{payload['kind']}, {len(payload['table'])} points",
                    (study_section(payload),))


def write_study_report(payload: Mapping[str, Any], out: str | Path, *, pdf: bool = True) -> list[Path]:
    """``study.html`` (and ``study.pdf``) in ``out``: the study's section, figures drawn once."""
    from .html import write_html
    from .pdf import write_pdf
    from .render import render_figures

    out = Path(out)
    document = study_document(payload)
    drawings = render_figures(document, jobs=1)   # two figures: a process pool costs more than it saves
    paths = [write_html(document, out / "study.html", drawings)]
    if pdf:
        write_pdf(document, out / "study.pdf", drawings)
        paths.append(out / "study.pdf")
    return paths


def _summary(payload) -> str:
    summary, kind = payload["summary"], payload["kind"]
    if kind == "monte_carlo":
        return (f"Monte Carlo of the controller {payload['settings']['controller']}: {summary['converged']} of "
                f"{summary['samples']} perturbations converged ({100 * summary['fraction_converged']:.2f} %), "
                f"in {len(payload['table'])} chunks (seed {payload['seed']} + chunk).")
    return (f"{summary['points']} points ({kind}): {summary['converged']} converged, robust performance "
            f"(mu < 1) at {summary['rp_achieved']}, mu from {summary['mu_min']:.4g} to {summary['mu_max']:.4g}. "
            f"Each point is a D-K design on {payload['settings']['nominal']} and "
            f"{payload['settings']['iterations']} trials of it.")


def _maps(payload, varied, key) -> list:
    xname, yname = varied
    xs, ys = payload["parameters"][xname], payload["parameters"][yname]
    mu, converged = np.full((len(ys), len(xs)), np.nan), np.zeros((len(ys), len(xs)))
    for row in payload["table"]:
        i, j = ys.index(row[yname]), xs.index(row[xname])
        mu[i, j], converged[i, j] = row["mu"], float(row["converged"])
    labels = {"xlabel": _NAMES.get(xname, xname), "ylabel": _NAMES.get(yname, yname)}
    return [
        Figure(f"mu of (5.1) of each point's design over {labels['xlabel']} x {labels['ylabel']} (white line: "
               "mu = 1, the robust performance boundary).",
               Plot(grid_figure, (xs, ys, mu.tolist()), {**labels, "label": "mu", "threshold": 1.0,
                                                          "title": "mu over the grid"}), f"{key}-mu"),
        Figure(f"Convergence map: whether each point's {payload['settings']['iterations']} trials settled "
               f"(RMS(e_K - e_K-1) <= {payload['settings']['rtol']:g} RMS(e_1)).",
               Plot(grid_figure, (xs, ys, converged.tolist()), {**labels, "label": "converged",
                                                                "categories": ("no", "yes"),
                                                                "title": "convergence map"}), f"{key}-converged"),
    ]


def _table(payload, key) -> Table:
    columns = list(payload["columns"]) or (list(payload["table"][0]) if payload["table"] else [])
    shown = [c for c in columns if c in _RESULTS or c in payload["parameters"] or c == "chunk"]
    rows = tuple(tuple(_cell(row[c]) for c in shown) for row in payload["table"])
    return Table(f"The study's points ({len(rows)} rows).", tuple(_RESULTS.get(c, _NAMES.get(c, c)) for c in shown),
                 rows, key=f"{key}-table")


def _cell(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)
