"""The bundled thesis case beside the thesis's printed numbers: each row says match or differs.

Only for a run configured with ``case.compare_with_thesis`` (the shipped thesis case): its
links name the thesis link they reproduce (``thesis_link``). Every row carries its tolerance
and the reason for it: a number the toolkit recomputes from the thesis's own printed models is
held to the printed precision or the uncertainty of reading a peak off a frequency grid; a
number the run gets from its own records (a virtual rig, not the thesis's rig) is held to what
identification on such records can promise; a sentence of the thesis ("converges to zero") is
turned into the test it states.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcbase.artifacts import decode_polynomials

from .document import Paragraph, Section, Table
from .layout import Case
from .performance import analysis_summary
from .thesis_numbers import (BEST_FIT, CONTROLLER_ORDER, REDUCED_DC_GAIN, REDUCED_MODELS, RP_PEAK,
                             RP_PEAK_FILTER, RP_VIOLATION_BAND)

__all__ = ["Comparison", "comparison_rows", "comparison_section"]

_GRID_PEAK = 1e-3   # a peak read on a frequency grid the thesis does not state: 0.1 %


@dataclass(frozen=True)
class Comparison:
    """One thesis number beside this run's, with the tolerance and the verdict."""

    quantity: str
    where: str
    thesis: str
    run: str
    tolerance: str
    match: bool

    @property
    def verdict(self) -> str:
        return "match" if self.match else "differs"

    def row(self) -> tuple[str, ...]:
        return (self.quantity, self.where, self.thesis, self.run, self.tolerance, self.verdict)


def _relative(ours: float, theirs: float, rtol: float) -> bool:
    return abs(ours - theirs) <= rtol * abs(theirs)


def comparison_rows(case: Case) -> list[Comparison]:
    """The comparison of the run's artifacts with the thesis (empty unless the run asks for it)."""
    if not case.thesis:
        return []
    rows: list[Comparison] = []
    for name in case.links():
        n = int(case.link(name).get("thesis_link", 0))
        if n:
            rows += _identification_rows(case, name, n) + _design_rows(case, name, n)
    rows += _thesis_controller_rows(case)
    for name in case.linked("export"):
        if case.link(name).get("thesis_link") == 2:
            rows += _digital_rows(case, name)
    for name in case.linked("simulate"):
        if case.link(name).get("thesis_link") == 2:
            rows += _learning_rows(case, name)
    rows += _adaptive_rows(case)
    return rows


def _identification_rows(case, name, n) -> list[Comparison]:
    rows = []
    plant = case.artifact(name, "plant")
    fit, order, table = BEST_FIT[n]
    if plant is not None:
        sel = plant.payload["selection"]
        rows.append(Comparison(f"{name}: best validation fit %", table, f"{fit}", f"{sel['validation_fit']:.4f}",
                               "1 percentage point (the thesis's rig, this run's records)",
                               abs(sel["validation_fit"] - fit) <= 1.0))
        rows.append(Comparison(f"{name}: selected closed-loop order", table, str(order), str(sel["order"]), "exact",
                               sel["order"] == order))
    nominal = case.artifact(name, "nominal")
    if nominal is not None:
        tf_num, tf_den = decode_polynomials(nominal.payload["tf"], f"{name}: nominal model")
        ours = np.sort(np.abs(np.roots(tf_den)))
        num, den, eq = REDUCED_MODELS[n]
        theirs = np.sort(np.abs(np.roots(den)))
        worst = float(np.max(np.abs(ours - theirs) / theirs)) if ours.size == theirs.size else np.inf
        # poles, not coefficients: the tiny high-order numerator coefficients only place zeros far
        # above the bandwidth and differ by large factors between equally good models
        rows.append(Comparison(f"{name}: reduced model pole magnitudes (rad/s)", eq,
                               ", ".join(f"{p:.4g}" for p in theirs), ", ".join(f"{p:.4g}" for p in ours),
                               "5 % on each (identified from records)", bool(worst <= 0.05)))
        at = 1.0 if nominal.payload["tf"].get("dt") else 0.0   # s = 0, or z = 1 for a discrete model
        dc = float(np.polyval(tf_num, at) / np.polyval(tf_den, at))
        rows.append(Comparison(f"{name}: reduced model DC gain", eq, f"{REDUCED_DC_GAIN[n]:.5g}", f"{dc:.5g}",
                               "1 % (identified from records)", _relative(dc, REDUCED_DC_GAIN[n], 0.01)))
    return rows


def _design_rows(case, name, n) -> list[Comparison]:
    controller = case.artifact(name, "controller")
    if controller is None or n != 2:  # the thesis designs for link 2 only
        return []
    p = controller.payload
    return [
        Comparison(f"{name}: robust performance peak, designed controller", RP_PEAK[2], f"{RP_PEAK[0]}",
                   f"{p['mu_peak']:.5f} (order {p['order']}; full order {p['full_order']}: {p['mu_peak_full']:.5f}"
                   + _design_basis(p) + ")",
                   "0.1 % (a peak on a frequency grid)", _relative(p["mu_peak"], RP_PEAK[0], _GRID_PEAK)),
        Comparison(f"{name}: controller order after reduction", CONTROLLER_ORDER[1], str(CONTROLLER_ORDER[0]),
                   str(p["order"]), "exact", p["order"] == CONTROLLER_ORDER[0]),
    ]


def _design_basis(p) -> str:
    """What the design differs from the thesis's in: its sample time and its W2."""
    parts = [] if p.get("dt") is None else [f"designed at {1000 * p['dt']:g} ms"]
    if p.get("cover"):
        parts.append(f"W2 the order-{p['cover']['order']} cover of the records' uncertainty set")
    return "".join(f"; {part}" for part in parts)


def _thesis_controller_rows(case) -> list[Comparison]:
    rows = []
    plain, filtered = case.artifact("thesis", "analysis"), case.artifact("thesis", "analysis-filter")
    if plain is not None:
        s = analysis_summary(plain)
        rows.append(Comparison("thesis controller on (4.11): peak", RP_PEAK[2], f"{RP_PEAK[0]}", f"{s['peak']:.5f}",
                               "0.1 % (a peak on a frequency grid)", _relative(s["peak"], RP_PEAK[0], _GRID_PEAK)))
        rows.append(Comparison("thesis controller on (4.11): peak frequency (rad/s)", RP_PEAK[2], f"about {RP_PEAK[1]}",
                               f"{s['frequency']:.3g}", "0.1 rad/s (read off the figure)",
                               abs(s["frequency"] - RP_PEAK[1]) <= 0.1))
    if filtered is not None:
        s = analysis_summary(filtered)
        lo, hi = RP_VIOLATION_BAND[0]
        rows.append(Comparison("thesis controller with the filter: peak", RP_PEAK_FILTER[1], f"{RP_PEAK_FILTER[0]}",
                               f"{s['peak']:.5f}", "0.1 % (a peak on a frequency grid)",
                               _relative(s["peak"], RP_PEAK_FILTER[0], _GRID_PEAK)))
        bands = s["violations"]
        ok = len(bands) == 1 and abs(bands[0][0] - lo) <= 0.5 and abs(bands[0][1] - hi) <= 0.5
        rows.append(Comparison("thesis controller with the filter: (5.1) violated between (rad/s)",
                               RP_VIOLATION_BAND[1], f"about {lo:g}-{hi:g}",
                               ", ".join(f"{a:.4g}-{b:.4g}" for a, b in bands) or "nowhere",
                               "0.5 rad/s at each end (\"about\": to the nearest rad/s)", ok))
    return rows


def _digital_rows(case, name) -> list[Comparison]:
    """The export in the sampled-data loop with (4.5), beside the thesis controller exported at the
    same rate (stage thesis/export): the thesis prints no digital figures, so the reference is its
    controller's, recomputed; a margin matches when ours is at least the thesis controller's."""
    ours, theirs = case.artifact(name, "export"), case.artifact("thesis", "export")
    if ours is None or theirs is None or "truth" not in ours.payload["sampled"]:
        return []
    o, t = ours.payload["sampled"]["truth"], theirs.payload["sampled"]["truth"]
    where = f"thesis controller (sec. 5.5) at {1000 * theirs.payload['dt']:g} ms, recomputed"
    label = f"{name}: export at {1000 * ours.payload['dt']:g} ms on (4.5)"
    rows = [Comparison(f"{label}: stable, largest |z|", where, f"{'yes' if t['stable'] else 'no'}, {t['max_pole']:.6f}",
                       f"{'yes' if o['stable'] else 'NO'}, {o['max_pole']:.6f}", "stable (|z| < 1)",
                       bool(o["stable"]))]
    for key, what, unit in (("gain_margin", "gain margin", ""), ("phase_margin", "phase margin", " deg"),
                            ("modulus_margin", "min |1 + L|", "")):
        # no gain increase destabilizing the loop: gain margin inf; no gain crossover: phase margin None
        mine, ref = (np.inf if v is None else float(v) for v in (o[key], t[key]))
        rows.append(Comparison(f"{label}: {what}", where, _margin(ref, unit), _margin(mine, unit),
                               "at least the thesis controller's", bool(mine >= ref)))
    return rows


def _margin(value: float, unit: str) -> str:
    return "infinite" if np.isinf(value) else f"{value:.4g}{unit}"


def _learning_rows(case, name) -> list[Comparison]:
    rows = []
    trials = {v: case.trials(name, v) for v in ("thesis", "unity", "high", "filter")}
    t = {v: a.payload["trials"] for v, a in trials.items() if a is not None}
    if "thesis" in t:
        last, limit = t["thesis"]["rms"][-1], t["thesis"]["limit_rms"]
        rows.append(Comparison(f"{name}: robust ILC, W1 = 1/(0.09 s + 1)", "sec. 5.5", "agrees with the limit (5.2)",
                               f"RMS {last:.4g} after {len(t['thesis']['rms'])} trials, limit {limit:.4g}",
                               "5 % of the limit", abs(last - limit) <= 0.05 * limit))
    if "unity" in t:
        rms = t["unity"]["rms"]
        rows.append(Comparison(f"{name}: robust ILC, W1 = 1", "sec. 5.5", "converges to zero",
                               f"RMS {rms[0]:.4g} -> {rms[-1]:.4g} after {len(rms)} trials (lowest {min(rms):.3g})",
                               "last trial below 0.1 % of the first", rms[-1] <= 1e-3 * rms[0]))
    if "high" in t and "thesis" in t:
        high, limit = t["high"]["rms"][-1], t["high"]["limit_rms"]
        # no limit: |W1 S_G| >= 1 somewhere, the fixed point (5.2) does not exist and the trials diverge
        bound = "none: |W1 S_G| reaches 1, no fixed point" if limit is None else f"{limit:.4g}"
        rows.append(Comparison(f"{name}: robust ILC, W1 = 4/(0.1 s + 1)", "sec. 5.5",
                               "converges to a higher non-zero value",
                               f"RMS {high:.4g} after {len(t['high']['rms'])} trials (limit {bound}; "
                               f"W1 = 1/(0.09 s + 1): {t['thesis']['rms'][-1]:.4g})",
                               "within 5 % of its limit (5.2), above the first W1's",
                               limit is not None and abs(high - limit) <= 0.05 * limit
                               and high > t["thesis"]["rms"][-1]))
    if "filter" in t:
        rms = t["filter"]["rms"]
        rows.append(Comparison(f"{name}: robust ILC with the 10 rad/s filter", "sec. 5.6, figs. 5.15, 5.16",
                               "converges on the rig", f"RMS {rms[0]:.4g} -> {rms[-1]:.4g}",
                               "last trial below 5 % of the first", rms[-1] <= 0.05 * rms[0]))
    return rows


def _adaptive_rows(case) -> list[Comparison]:
    rows = []
    for variant in ("sgn", "filtered"):
        artifact = case.adaptive(variant)
        if artifact is not None:
            rms = np.asarray(artifact.payload["adaptive"]["rms"])
            rows.append(Comparison(f"adaptive ILC ({variant}): RMS error, last / first trial", "sec. 6.2, fig. 6.3",
                                   "decreases", f"joint 1 {100 * rms[-1, 0] / rms[0, 0]:.1f} %, joint 2 "
                                   f"{100 * rms[-1, 1] / rms[0, 1]:.1f} %", "below 100 % on both joints",
                                   bool(np.all(rms[-1] < rms[0]))))
    return rows


def comparison_section(case: Case) -> list[Section]:
    rows = comparison_rows(case)
    if not rows:
        return []
    differ = [r.quantity for r in rows if not r.match]
    text = ("Each number the thesis reports, beside the value of this run (read from the run's artifacts), with the "
            "tolerance it is held to. The thesis identified its models on its physical rig; this run's records come "
            "from the virtual rig with the thesis's identified plants (4.4), (4.5) as truth, so identification rows "
            "compare two experiments, and design and learning rows what follows from them. ")
    text += (f"{len(rows) - len(differ)} of {len(rows)} rows match; the summary lists the {len(differ)} that differ."
             if differ else f"All {len(rows)} rows match.")
    return [Section("Thesis vs this run", (
        Paragraph(text),
        Table("Thesis vs this run", ("quantity", "thesis", "thesis value", "this run", "tolerance", "verdict"),
              tuple(r.row() for r in rows), key="thesis-vs-run-table"),
    ), key="thesis-vs-run")]
