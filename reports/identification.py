"""Report sections of thesis ch. 4: order tables, model outputs, reduced models."""

from __future__ import annotations

import numpy as np

from ilcbase.artifacts import decode_array, decode_system

from .document import Figure, Paragraph, Section, Table
from .figures import bode_figure, time_figure
from .layout import Case
from .thesis_numbers import BEST_FIT, REDUCED_MODELS

__all__ = ["identification_section", "reduction_section", "polynomial"]


def identification_section(case: Case, links: list[int]) -> Section:
    """Tables 4.1/4.2 and figs. 4.4/4.5 for each identified link."""
    blocks = [Paragraph(
        "Closed-loop ARX models T(z) of every order are fitted to the square-wave record; each is turned into "
        "a plant by the indirect method (4.1) and scored by set-point following on the varying-square record "
        "(fit (4.3)). The order with the best validation fit is selected.")]
    for link in links:
        plant = case.artifact(f"link{link}", "plant")
        if plant is None:
            blocks.append(Paragraph(f"Link {link}: the identification stage has not run."))
            continue
        p = plant.payload
        thesis_fit, thesis_order, table_name = BEST_FIT[link]
        rows = tuple((str(r["order"]), _pct(r["estimation_fit"]), _pct(r["validation_fit"]), str(r["plant_order"]),
                      "yes" if r["stable"] else "no") for r in p["table"])
        blocks.append(Table(f"Link {link}: closed-loop identification (cf. thesis {table_name}; records "
                            f"{p['records']['estimation']} / {p['records']['validation']})",
                            ("order", "estimation fit %", "validation fit %", "plant states", "stable"), rows,
                            key=f"orders-link{link}"))
        sel = p["selection"]
        blocks.append(Paragraph(
            f"Link {link}: selected order {sel['order']}, validation fit {sel['validation_fit']:.4f} % "
            f"(thesis: order {thesis_order}, {thesis_fit} % on its rig's square-wave record)."))
        v = p["validation"]
        t = np.arange(len(v["y"])) * v["dt"]
        blocks.append(Figure(
            f"Link {link}: measured and model outputs on the validation record (cf. thesis fig. 4.{3 + link})",
            time_figure(t, {"set-point r": v["r"], "measured y": v["y"], "model": v["yhat"]}, ylabel="position (deg)"),
            key=f"fig-outputs-link{link}"))
    return Section("System identification", tuple(blocks), key="identification")


def reduction_section(case: Case, links: list[int]) -> Section:
    """Figs. 4.6-4.9 and the reduced models beside (4.10), (4.11)."""
    blocks = [Paragraph(
        "The identified plant is reduced to order 3 by balanced singular perturbation (4.9), which keeps the "
        "DC gain; the a-priori bound is twice the sum of the discarded Hankel singular values.")]
    for link in links:
        nominal = case.artifact(f"link{link}", "nominal")
        if nominal is None:
            blocks.append(Paragraph(f"Link {link}: the reduction stage has not run."))
            continue
        p, arrays = nominal.payload, nominal.arrays
        tf = decode_system(p["tf"])
        num, den = np.asarray(tf.num[0][0], float), np.asarray(tf.den[0][0], float)
        t_num, t_den, eq = REDUCED_MODELS[link]
        hsv = decode_array(p["hsv"]) if isinstance(p["hsv"], dict) else np.asarray(p["hsv"])
        dc_full = _real(p["dc_full"])
        blocks.append(Table(
            f"Link {link}: order-{p['order']} {p['method'].upper()} model (ours) beside thesis {eq}",
            ("", "numerator", "denominator", "DC gain"),
            (("this run", polynomial(num), polynomial(den), f"{_real(p['dc_reduced']):.5g}"),
             ("thesis", polynomial(t_num), polynomial(t_den), f"{t_num[-1] / t_den[-1]:.5g}")),
            key=f"reduced-link{link}"))
        blocks.append(Paragraph(
            f"Link {link}: identified plant of {hsv.size} states, DC gain {dc_full:.5g}; Hankel singular values "
            f"{', '.join(f'{h:.3g}' for h in hsv[:6])}{', ...' if hsv.size > 6 else ''}; a-priori error bound "
            f"{p['bound']:.3g}, measured H-infinity error {p['error']:.3g} at {p['error_frequency']:.4g} rad/s."))
        blocks.append(Figure(
            f"Link {link}: identified and BSPA-reduced plant (cf. thesis figs. 4.{4 + 2 * link} and 4.{5 + 2 * link})",
            bode_figure(arrays["omega"], {"identified G": arrays["full"][:, 0, 0],
                                          f"reduced, order {p['order']}": arrays["reduced"][:, 0, 0]}),
            key=f"fig-bode-link{link}"))
    return Section("Model reduction", tuple(blocks), key="reduction")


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


def _real(value) -> float:
    array = decode_array(value) if isinstance(value, dict) else np.asarray(value)
    return float(np.real(array).ravel()[0])
