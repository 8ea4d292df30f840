"""Report sections of thesis ch. 4: order tables, model outputs, reduced models."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ilcbase.artifacts import decode_array, decode_polynomials, system_order

from .document import Figure, Paragraph, Plot, Section, Table
from .figures import bode_figure, fit_figure
from .layout import Case
from .thesis_numbers import BEST_FIT, REDUCED_MODELS

__all__ = ["identification_section", "reduction_section", "polynomial", "thesis_response"]


def identification_section(case: Case) -> list[Section]:
    """Per link: route and why, the order tables (cf. Tables 4.1/4.2) condensed, diagnostics, the
    validation outputs (cf. figs. 4.4/4.5). The plant artifact keeps the full table."""
    links = case.linked("identify")
    if not links:
        return []
    blocks = [Paragraph(
        "Each link's records choose the route to the plant: when the command u stays off its rails the loop is "
        "linear and the indirect method (4.1) recovers G from fits of the closed loop T(z); when u saturates, the "
        "direct or projection routes, which stay consistent. Every order of the sweep is fitted by each kind of "
        "fit (ARX; output-error and Box-Jenkins by prediction error; decimated), each fit is turned into a plant "
        "and scored by set-point following on the validation record (fit (4.3)); the selection rule picks among "
        "them. The tables show the best order of each kind of fit and the sweep of the kind selected; the plant "
        "artifact holds every row with its information criteria and residual statistics.")]
    for name in links:
        plant = case.artifact(name, "plant")
        if plant is not None:
            blocks += _link_identification(case, name, plant)
    return [Section("System identification", tuple(blocks), key="identification")]


def _link_identification(case: Case, name: str, plant) -> list:
    p, link = plant.payload, case.link(name)
    thesis = _thesis_link(case, name)
    sel = p["selection"]
    chosen = (sel["order"], sel["route"], sel["fit"])
    records = f"{Path(link['estimation']).name} (estimation) and {Path(link['validation']).name} (validation)"
    blocks = [Paragraph(f"{name}: records {records}; controller during the experiments "
                        f"{_controller_text(p.get('controller'))}. Route {p['route']}: {p['route_reason']}. "
                        f"{_saturation_text(p)}")]
    kinds = _best_per_kind(p["table"])
    blocks.append(Table(f"{name}: the best order of each kind of fit (validation fit)",
                        ("route", "fit", "order", "estimation fit %", "validation fit %", "AIC", "plant states",
                         "stable"),
                        tuple((r["route"], r["fit"] + (" (selected)" if (r["route"], r["fit"]) == chosen[1:] else ""),
                               str(r["order"]), _pct(r["estimation_fit"]), _pct(r["validation_fit"]), _number(r["aic"]),
                               str(r["plant_order"]), "yes" if r["stable"] else "no") for r in kinds),
                        key=f"fits-{name}"))
    sweep = [r for r in p["table"] if (r["route"], r["fit"]) == chosen[1:]]
    cf = f"; cf. thesis {BEST_FIT[thesis][2]}" if thesis else ""
    blocks.append(Table(f"{name}: order sweep of the selected fit, {sel['route']} {sel['fit']}{cf}",
                        ("order", "estimation fit %", "validation fit %", "AIC", "MDL", "residual whiteness",
                         "cross-correlation", "plant states", "stable"),
                        tuple((str(r["order"]) + (" <" if r["order"] == chosen[0] else ""), _pct(r["estimation_fit"]),
                               _pct(r["validation_fit"]), _number(r["aic"]), _number(r["mdl"]),
                               _number(r["whiteness"], ".3g"), _number(r["cross_correlation"], ".3g"),
                               str(r["plant_order"]), "yes" if r["stable"] else "no") for r in sweep),
                        key=f"orders-{name}"))
    text = (f"{name}: selected order {sel['order']} ({sel['route']} {sel['fit']}), validation fit "
            f"{sel['validation_fit']:.4f} %, by the rule '{sel['rule']}': {sel['reason']}.")
    if thesis:
        fit, order, _ = BEST_FIT[thesis]
        text += f" The thesis: order {order}, {fit} % on its rig's square-wave record."
    blocks.append(Paragraph(text + " " + _diagnostics_text(p)))
    v = p["validation"]
    t = np.arange(len(v["y"])) * v["dt"]
    cf = f" (cf. thesis fig. 4.{3 + thesis})" if thesis else ""
    blocks.append(Figure(
        f"{name}: measured and model output on the validation record {Path(link['validation']).name}, and "
        f"their difference{cf}",
        Plot(fit_figure, (t, np.asarray(v["r"]), np.asarray(v["y"]), np.asarray(v["yhat"])),
             {"ylabel": "position (deg)"}), key=f"fig-outputs-{name}"))
    return blocks


def _best_per_kind(table) -> list[dict]:
    """The row of best validation fit of each (route, fit), in the order the kinds were fitted."""
    best: dict[tuple, dict] = {}
    for row in table:
        kind = (row["route"], row["fit"])
        score = -np.inf if row["validation_fit"] is None else row["validation_fit"]
        held = best.get(kind)
        if held is None or score > (-np.inf if held["validation_fit"] is None else held["validation_fit"]):
            best[kind] = row
    return list(best.values())


def _saturation_text(p) -> str:
    sat = p.get("saturation") or {}
    parts = []
    for record in ("estimation", "validation"):
        s = sat.get(record)
        if s:
            parts.append(f"{record} record {100 * s['fraction']:.3g} % of the samples at a rail" if s["saturated"]
                         else f"{record} record: u holds no rail")
    return ("Command saturation: " + "; ".join(parts) + ".") if parts else ""


def _diagnostics_text(p) -> str:
    """Friction, residual tests, experiment advice, notes and warnings of the identification, in words."""
    parts = []
    if p.get("friction"):
        parts.append(f"Coulomb friction at the plant input estimated at {p['friction']['level']:.4g} V.")
    r = p.get("residuals")
    if r:
        parts.append(f"Residuals of the selected fit: auto-correlation {'white' if r['white'] else 'NOT white'} "
                     f"(statistic {r['auto_statistic']:.4g}, 99 % limit {r['auto_threshold']:.4g}), cross-correlation "
                     f"with {r['input']} {'independent' if r['independent'] else 'CORRELATED'} (statistic "
                     f"{r['cross_statistic']:.4g}, limit {r['cross_threshold']:.4g}).")
    a = p.get("advice")
    if a:
        verdict = "the records are long enough" if a["sufficient"] else (
            f"the records hold their levels {a['current_hold']:.3g} s: too short for that accuracy")
        parts.append(f"Experiment advice: slowest pole {a['slowest_pole']:.4g} rad/s (time constant "
                     f"{a['time_constant']:.4g} s); for a DC gain within {100 * a['dc_accuracy']:g} % hold each "
                     f"set-point level {a['hold']:.4g} s (a square wave of {a['frequency']:.4g} Hz over "
                     f"{a['record_length']:.4g} s); {verdict}.")
    parts += [f"Note: {n}." for n in p.get("notes", [])]
    parts += [f"Warning: {w}." for w in p.get("warnings", [])]
    return " ".join(parts)


def reduction_section(case: Case) -> list[Section]:
    """Identified and reduced plants (cf. figs. 4.6-4.9), the reduced models (cf. (4.10), (4.11))."""
    links = [n for n in case.linked("reduce") if case.artifact(n, "nominal") is not None]
    if not links:
        return []
    orders = sorted({case.artifact(n, "nominal").payload["order"] for n in links})
    blocks = [Paragraph(
        f"The identified plant is reduced to order {', '.join(map(str, orders))} by balanced singular perturbation "
        "(4.9), which keeps the DC gain (or by balanced truncation where configured); the a-priori bound is twice "
        "the sum of the discarded Hankel singular values.")]
    reference = case.artifact("thesis", "reference")
    for name in links:
        nominal = case.artifact(name, "nominal")
        p, arrays = nominal.payload, nominal.arrays
        num, den = decode_polynomials(p["tf"], f"{name}: nominal model")
        rows = [("this run", polynomial(num), polynomial(den), f"{_real(p['dc_reduced']):.5g}")]
        thesis = _thesis_link(case, name)
        if thesis:
            t_num, t_den, eq = REDUCED_MODELS[thesis]
            rows.append((f"thesis {eq}", polynomial(t_num), polynomial(t_den), f"{t_num[-1] / t_den[-1]:.5g}"))
        blocks.append(Table(f"{name}: order-{p['order']} {p['method'].upper()} model Gn",
                            ("", "numerator", "denominator", "DC gain"), tuple(rows), key=f"reduced-{name}"))
        hsv = decode_array(p["hsv"]) if isinstance(p["hsv"], dict) else np.asarray(p["hsv"])
        blocks.append(Paragraph(
            f"{name}: identified plant of {hsv.size} states, DC gain {_real(p['dc_full']):.5g}; Hankel singular "
            f"values {', '.join(f'{h:.3g}' for h in hsv[:6])}{', ...' if hsv.size > 6 else ''}; a-priori error "
            f"bound {p['bound']:.3g}, measured H-infinity error {p['error']:.3g} at {p['error_frequency']:.4g} rad/s."))
        curves = {"identified G": arrays["full"][:, 0, 0], f"reduced Gn, order {p['order']}": arrays["reduced"][:, 0, 0]}
        cf = ""
        if thesis and reference is not None:
            curves[f"thesis (4.{3 + thesis}), identified"] = thesis_response(reference, f"thesis-g{thesis}")
            curves[f"thesis {REDUCED_MODELS[thesis][2][4:]}, reduced"] = thesis_response(reference, f"thesis-g{thesis}r")
            cf = f" (cf. thesis figs. 4.{4 + 2 * thesis} and 4.{5 + 2 * thesis})"
        blocks.append(Figure(f"{name}: identified and reduced plant{cf}",
                             Plot(bode_figure, (arrays["omega"], curves)), key=f"fig-bode-{name}"))
    return [Section("Model reduction", tuple(blocks), key="reduction")]


def thesis_response(reference, model: str) -> tuple[np.ndarray, np.ndarray]:
    """(omega, response) of a thesis model from the run's ``thesis/reference`` artifact."""
    return reference.arrays["omega"], reference.arrays[model]


def _thesis_link(case: Case, name: str) -> int:
    """The thesis link (1, 2) a link reproduces, in the thesis case; 0 otherwise."""
    return int(case.link(name).get("thesis_link", 0)) if case.thesis else 0


def _controller_text(controller) -> str:
    if not controller:
        return "as in the records"
    if controller.get("type") == "pd":
        return (f"PD (4.2) with Kp = {controller['kp']:g}, Kd = {controller['kd']:g}, fc = {controller['fc']:g} rad/s, "
                f"{controller.get('discretization', 'tustin')} at the rig's sample time")
    if controller.get("type") == "lti":
        return _lti_text(controller)
    return ", ".join(f"{k} = {v}" for k, v in controller.items())


def _lti_text(controller) -> str:
    """'LTI C(s) = TEXT, tustin at ...': the text the user gave (a transfer function or a model file)."""
    text, discrete = controller.get("text", ""), bool(controller.get("system", {}).get("dt"))
    if text.endswith((".json", ".mat")):
        form = f"from the model file {Path(text).name}"
    elif text:
        form = f"{'C(z)' if discrete else 'C(s)'} = {text}"
    else:
        form = f"of order {system_order(controller['system'], 'controller')}"
    run = "run as it is" if discrete else f"{controller.get('discretization', 'tustin')} at the rig's sample time"
    return f"LTI {form}, {run}"


def polynomial(coefficients) -> str:
    """Coefficients, highest power first, as a compact polynomial in s."""
    coefficients = np.asarray(coefficients, float)
    degree = coefficients.size - 1
    terms = []
    for power, c in zip(range(degree, -1, -1), coefficients):
        if c == 0:
            continue
        s = "" if power == 0 else ("s" if power == 1 else f"s^{power}")
        value = f"{abs(c):.4g}"
        body = s if (value == "1" and s) else (f"{value} {s}".strip())
        terms.append(("- " if c < 0 else "+ ") + body)
    text = " ".join(terms) or "0"
    return text[2:] if text.startswith("+ ") else "-" + text[2:]


def _pct(value) -> str:
    return "unstable" if value is None else f"{value:.4f}"


def _number(value, spec: str = ".6g") -> str:
    return "-" if value is None else format(value, spec)


def _real(value) -> float:
    array = decode_array(value) if isinstance(value, dict) else np.asarray(value)
    return float(np.real(array).ravel()[0])
